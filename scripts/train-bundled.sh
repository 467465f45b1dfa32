#!/usr/bin/env bash
# Train (or resume) the demo's first four bundled models at 128 px (noise level 1.0, as they
# were trained) and export them into public/models. Resumable; see scripts/train-models.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
MODELS=${MODELS:-"bubbly_0101:euler bubbly_0101:rk4 honeycombed_0061:rk4 banded_0037:rk4"} \
  TRAIN_DIR=training/bundled SIZE=128 NOISE_LEVEL=1.0 exec scripts/train-models.sh
