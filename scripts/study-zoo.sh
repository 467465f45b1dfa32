#!/usr/bin/env bash
# The study on the model zoo (scripts/train-zoo.sh): every exported zoo model of SIZE px whose
# texture has all three training solvers (Euler, Heun, RK4) exported, tested with Euler, Heun
# and RK4 at dt 1, 0.5 and 0.1, then Tables II-VI, the plots and the texture grid written to
# OUT (docs/results/zoo). Incremental: nca-eval caches each model's results by its weights in
# EVAL_DIR, so a rerun after more textures finish evaluates only the new models. The caches sit
# in training/zoo/study-cache, tracked beside the checkpoints (about 2.5 MB), because evaluating
# the zoo again from nothing costs about 15 minutes of CPU per model: committed, the study
# resumes on a fresh machine as the training does.
#
# The same models also run under dopri5 (the exact flow; rtol 1e-3, atol 1e-6) with the
# same horizon, window, runs and grid, cached in EXACT_DIR; the tables gain its "exact dopri5"
# columns and the exact_flow table. training.md and training.csv record what the models cost to
# train (nca-training-summary); stiffness.md and stiffness.csv the eigenvalues of each model's
# Jacobian at its grown texture and the step each solver can take there (nca-stiffness, 2 to 4
# minutes per model, cached by weights in STIFFNESS_DIR); stiffness_points.md and .csv set each
# fixed-step point's largest step amplification |R| beside its outcome.
#
# Reduced scale against the paper (docs/results/README.md lists it): RUNS runs per point
# instead of 10 and a GRID px grid instead of 128; the horizon (1000 time units) and the score
# window (the last 300) are the paper's.
set -euo pipefail
cd "$(dirname "$0")/.."
SIZE=${SIZE:-128}
RUNS=${RUNS:-4}
GRID=${GRID:-64}
OUT=${OUT:-docs/results/zoo}
EVAL_DIR=${EVAL_DIR:-training/zoo/study-cache/eval}
EXACT_DIR=${EXACT_DIR:-training/zoo/study-cache/eval-exact}
STIFFNESS_DIR=${STIFFNESS_DIR:-training/zoo/study-cache/stiffness}
scripts/setup-python.sh
bin=tools/train_py/.venv/bin
models=()
for first in public/models/*-euler-"${SIZE}"px; do
  [[ -f $first/model.json ]] || continue
  texture=$(basename "$first" "-euler-${SIZE}px")
  triple=("public/models/$texture-euler-${SIZE}px" "public/models/$texture-heun-${SIZE}px" "public/models/$texture-rk4-${SIZE}px")
  complete=1
  for m in "${triple[@]}"; do [[ -f $m/model.json ]] || complete=0; done
  if ((complete)); then models+=("${triple[@]}"); else echo "study-zoo: $texture not complete yet, left out"; fi
done
if ((${#models[@]} == 0)); then
  echo "study-zoo: no texture has all three ${SIZE} px models exported yet" >&2
  exit 1
fi
echo "study-zoo: $((${#models[@]} / 3)) textures"
"$bin/nca-eval" "${models[@]}" --textures-dir data/textures --out "$EVAL_DIR" \
  --solvers euler heun rk4 --dts 1.0 0.5 0.1 --horizon 1000 --window 300 --runs "$RUNS" \
  --size "$GRID" --seed 7 --no-progress
"$bin/nca-eval" "${models[@]}" --textures-dir data/textures --out "$EXACT_DIR" \
  --solvers dopri5 --rtol 1e-3 --atol 1e-6 --horizon 1000 --window 300 --runs "$RUNS" \
  --size "$GRID" --seed 7 --no-progress
# What scripts/study-queue.sh has finished: the seed replicates' evaluation (the primary
# comparison's confirmatory test, the variance components) and the reference-flow validation.
extra=()
cache=training/zoo/study-cache
[[ -f $cache/eval-replicates/results.json ]] && extra+=(--replicates "$cache/eval-replicates")
references=()
for d in "$cache"/reference/*/; do [[ -f $d/results.json ]] && references+=("$d"); done
((${#references[@]})) && extra+=(--reference "${references[@]}")
[[ -f $cache/trajectories/trajectories.csv ]] && extra+=(--trajectories "$cache/trajectories")
"$bin/nca-study" --from-eval "$EVAL_DIR" "$EXACT_DIR" "${extra[@]}" --out "$OUT"
"$bin/nca-training-summary" "${models[@]}" --out "$OUT"
"$bin/nca-stiffness" "${models[@]}" --out "$OUT" --size "$GRID" --seed 7 --cache "$STIFFNESS_DIR" \
  --against "$EVAL_DIR"
