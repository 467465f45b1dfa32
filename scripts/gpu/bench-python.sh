#!/usr/bin/env bash
# On a GPU machine (see paper-study.sh): training speed for K = 1, 4, 20 models trained together
# at 128 px, fp32 and TF32, with the projection of the paper's training set, then the batched
# evaluation benchmark; tables into OUT/bench-python.md.
set -uo pipefail
cd "$(dirname "$0")/../.."
out=${1:?usage: bench-python.sh OUT}
export PYTHONPATH=$PWD/tools/train_py NCA_LAB_CACHE=$PWD/.gpu-carry/cache PYTHONUNBUFFERED=1
mkdir -p "$out"
run() { python3 -m nca_lab "$@" --image .gpu-carry/textures/bubbly_0101.jpg; }
{
  run bench-train --device cuda --sizes 128 --models 1 4 20 --iterations 3 --project-paper
  run bench-train --device cuda --sizes 128 --models 20 --iterations 3 --no-baseline --tf32 --project-paper
  python3 -m nca_lab bench-eval --device cuda --textures-dir .gpu-carry/textures
} 2>&1 | tee "$out/bench-python.md"
