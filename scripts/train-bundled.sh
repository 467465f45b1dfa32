#!/usr/bin/env bash
# Train (or resume) the demo's first four bundled models at 128 px (noise level 1.0, as they
# were trained) and export them into public/models. Resumable; see scripts/train-models.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
models=${MODELS:-"bubbly_0101:euler bubbly_0101:rk4 honeycombed_0061:rk4 banded_0037:rk4"}
MODELS=$models TRAIN_DIR=training/bundled SIZE=128 NOISE_LEVEL=1.0 scripts/train-models.sh
# The gate: every bundled model must grow its texture (nca-quality --strict exits 1 naming the ones that fail).
folders=()
for spec in $models; do IFS=: read -r texture solver _ <<< "$spec"; folders+=("public/models/$texture-$solver"); done
tools/train_py/.venv/bin/nca-quality "${folders[@]}" --strict --no-progress --out training/bundled/quality
