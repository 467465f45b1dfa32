#!/usr/bin/env bash
# Brings every model folder of the repository up to the current format (docs/model-format.md,
# "Versioning"): the shipped models, the golden fixtures and the e2e fixture models, or the folders
# given as arguments. Records files.onnx_sha256 where it is missing and rebuilds a field.onnx of
# before the angle input from model.json's weights; refuses (exit status 1) a field.onnx that is
# neither. Idempotent: rerun it whenever model folders exported by an older nca-export appear;
# folders already current are not touched (python -m nca_lab migrate, nca_lab/migrate.py).
set -euo pipefail
cd "$(dirname "$0")/.."
py=tools/train_py/.venv/bin/python
[ -x "$py" ] || py=python3
if [ "$#" -eq 0 ]; then
  set -- public/models/*/ public/models/replicates/*/ tests/fixtures/golden*/ tests/e2e/fixtures/models/*/
fi
folders=()
for f in "$@"; do
  [ -f "$f/model.json" ] && folders+=("$f")
done
PYTHONPATH=tools/train_py exec "$py" -m nca_lab migrate "${folders[@]}"
