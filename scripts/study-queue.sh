#!/usr/bin/env bash
# The study's background queue (docs/results/README.md, "Pre-registration", "Seed noise against
# solver effects", "Which flow is the exact one", "A 128 px test grid"), in order, on two
# single-threaded workers. Every stage is resumable (training from its checkpoints, every
# evaluation from its per-model cache), so a session starts this under nohup and a stop loses at
# most the model in progress:
#
#   nohup scripts/study-queue.sh >> training/zoo/logs/queue.log 2>&1 &
#
# 1. the 18 seed replicates (banded_0037, cracked_0085, dotted_0201 x Euler, Heun, RK4 x seeds 1
#    and 2; scripts/train-zoo.sh, its two workers);
# 2. two evaluation workers side by side, each a list of nca-eval runs with the zoo's protocol
#    (1000 time units scored over the last 300, 4 runs from seed 7, a 64 px grid):
#    - worker A: the replicates at the zoo's fixed-step points; then the 128 px test-grid check
#      (the replicated textures' seed-0 models under Euler, Heun and RK4 at dt 1 and 0.1, 2 runs,
#      and the floor of each target at 128 px);
#    - worker B: the reference-flow ladder on the 24 zoo models (dopri5 at rtol 1e-4 and 1e-5,
#      atol scaled alike; bs3 at 1e-4; the state differences of nca-trajectories; RK4 at dt 0.05,
#      the longest, last; dopri5 at 1e-3 and RK4 at dt 0.1 are the zoo's cached points);
# 3. the tables: scripts/study-zoo.sh (which picks up every cache that exists) and the 128 px
#    tables.
# Logs: training/zoo/logs/queue-{A,B}.log. The caches are committed like the zoo's.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-python.sh
bin=tools/train_py/.venv/bin
cache=training/zoo/study-cache
replicated="banded_0037 cracked_0085 dotted_0201"
export NCA_LAB_THREADS=1
protocol=(--textures-dir data/textures --horizon 1000 --window 300 --runs 4 --size 64 --seed 7 --no-progress)

TEXTURES=$replicated SEEDS="1 2" scripts/train-zoo.sh

zoo_models() { for t in banded_0037 bubbly_0101 cracked_0085 dotted_0201 fibrous_0145 flames honeycombed_0061 interlaced_0081; do
  for s in euler heun rk4; do echo "public/models/$t-$s-128px"; done; done; }
mapfile -t zoo < <(zoo_models)
mapfile -t replicates < <(for t in $replicated; do for s in euler heun rk4; do for n in 1 2; do echo "public/models/replicates/$t-$s-128px-seed$n"; done; done; done)
mapfile -t seed0 < <(for t in $replicated; do for s in euler heun rk4; do echo "public/models/$t-$s-128px"; done; done)

worker_a() {
  "$bin/nca-eval" "${replicates[@]}" --out $cache/eval-replicates --solvers euler heun rk4 --dts 1.0 0.5 0.1 "${protocol[@]}"
  # 2 runs: a 128 px grid holds 4x the cells of a 64 px one, so 2 runs average as many cells as 8 there.
  "$bin/nca-eval" "${seed0[@]}" --out $cache/eval-128 --solvers euler heun rk4 --dts 1.0 0.1 --textures-dir data/textures \
    --horizon 1000 --window 300 --runs 2 --size 128 --seed 7 --no-progress
  "$bin/nca-quality" public/models/{banded_0037,cracked_0085,dotted_0201}-euler-128px --size 128 --runs 2 --seed 7 --no-progress \
    --textures-dir data/textures --out docs/results/zoo-128/quality
}

worker_b() {
  "$bin/nca-eval" "${zoo[@]}" --out $cache/reference/dopri5-1e-4 --solvers dopri5 --rtol 1e-4 --atol 1e-7 "${protocol[@]}"
  "$bin/nca-eval" "${zoo[@]}" --out $cache/reference/dopri5-1e-5 --solvers dopri5 --rtol 1e-5 --atol 1e-8 "${protocol[@]}"
  "$bin/nca-eval" "${zoo[@]}" --out $cache/reference/bs3-1e-4 --solvers bs3 --rtol 1e-4 --atol 1e-7 "${protocol[@]}"
  "$bin/nca-trajectories" "${zoo[@]}" --out $cache/trajectories --until 50 --every 1 --runs 4 --size 64 --seed 7 --no-progress
  "$bin/nca-eval" "${zoo[@]}" --out $cache/reference/rk4-0.05 --solvers rk4 --dts 0.05 "${protocol[@]}"
}

worker_a >> training/zoo/logs/queue-A.log 2>&1 &
a=$!
worker_b >> training/zoo/logs/queue-B.log 2>&1 &
b=$!
status=0
wait $a || status=1
wait $b || status=1
((status == 0)) || { echo "study-queue: an evaluation worker failed; see training/zoo/logs/queue-{A,B}.log" >&2; exit 1; }

scripts/study-zoo.sh
"$bin/nca-study" --from-eval $cache/eval-128 --out docs/results/zoo-128
echo "study-queue: done"
