#!/usr/bin/env bash
# Records files.onnx_sha256 (the SHA-256 of field.onnx) in every model folder of the repository
# that lacks it: the shipped models, the golden fixtures and the e2e fixture models, or the folders
# given as arguments. Idempotent: rerun it whenever model folders exported by an older nca-export
# appear; folders already current are not touched (python -m nca_lab digest, docs/model-format.md).
set -euo pipefail
cd "$(dirname "$0")/.."
py=tools/train_py/.venv/bin/python
[ -x "$py" ] || py=python3
if [ "$#" -eq 0 ]; then
  set -- public/models/*/ tests/fixtures/golden*/ tests/e2e/fixtures/models/*/
fi
folders=()
for f in "$@"; do
  [ -f "$f/model.json" ] && folders+=("$f")
done
PYTHONPATH=tools/train_py exec "$py" -m nca_lab digest "${folders[@]}"
