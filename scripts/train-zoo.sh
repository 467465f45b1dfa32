#!/usr/bin/env bash
# Train (or resume) the model zoo: every texture of TEXTURES with Euler, Heun and RK4 at dt 1,
# 1000 iterations, SIZE px, the seed paper's noise level 0.15, exported into public/models as
# <texture>-<solver>-<SIZE>px. Models are shared out over WORKERS processes of one thread each
# (on 2 cores two single-threaded runs train more per hour than one run on two threads), texture
# by texture, each job to the least-loaded worker (RK4 costs about 2.5 Euler iterations, Heun
# 1.65), so a texture's three models finish at about the same time. Resumable: rerun after a stop.
# Logs: training/zoo/logs/worker-N.log.
#
# Seed replicates: SEEDS="1 2" trains TEXTURES x {Euler, Heun, RK4} once per seed instead (nca-train
# --seed), every other setting the same, seed by seed, into training/zoo/<id>-seed<N> and exported
# as <id>-seed<N> into public/models/replicates (its own manifest.json: the demo's picker keeps one
# card per model, the study finds the replicates there). The replicates of the study
# (docs/results/README.md, "Pre-registration") are
#   TEXTURES="banded_0037 cracked_0085 dotted_0201" SEEDS="1 2" scripts/train-zoo.sh
#
# Why 128 px: the 64 px pilot (banded_0037, bubbly_0101; docs/results/pilot) showed the paper's
# Table II signature only in part: the RK4-trained banded model diverges under Euler at dt 1,
# the RK4-trained bubbly model does not (its loss doubles instead). At 128 px all three bundled
# RK4-trained models diverge under Euler at dt 1, as in the paper, so the zoo is trained at the
# paper's size. The pilot's 64 px models stay in public/models (SIZE=64 resumes or redoes them).
set -euo pipefail
cd "$(dirname "$0")/.."
# The pilot's two textures first, then the rest of the zoo: varied kinds from the paper's 20.
TEXTURES=${TEXTURES:-"banded_0037 bubbly_0101 honeycombed_0061 dotted_0201 cracked_0085 fibrous_0145 interlaced_0081 flames"}
# Models retrained with another seed after failing nca-quality ("texture:solver:seed"; why:
# docs/results/README.md, the zoo's row); every other setting is the same.
RESEEDED=${RESEEDED:-"flames:euler:1"}
SEEDS=${SEEDS:-}
SIZE=${SIZE:-128}
WORKERS=${WORKERS:-2}
replicates=()
if [[ -n $SEEDS ]]; then
  RESEEDED=""
  replicates=(SEED_IN_ID=1 EXPORT_DIR=public/models/replicates)
fi
scripts/setup-python.sh
mkdir -p training/zoo/logs
# Each "texture:solver[:seed]" job, in texture order, goes to the least-loaded worker.
mapfile -t lists < <(
  for s in ${SEEDS:--}; do  # "-": no seed of its own
    for t in $TEXTURES; do printf '%s rk4 250 %s\n%s heun 165 %s\n%s euler 100 %s\n' "$t" "$s" "$t" "$s" "$t" "$s"; done
  done |
    awk -v n="$WORKERS" -v reseeded="$RESEEDED" '
      BEGIN { k = split(reseeded, r, " "); for (i = 1; i <= k; i++) { split(r[i], f, ":"); seed[f[1] ":" f[2]] = ":" f[3] } }
      { best = 0; for (w = 1; w < n; w++) if (load[w] < load[best]) best = w;
        s = $4 != "-" ? ":" $4 : seed[$1 ":" $2]
        load[best] += $3; jobs[best] = jobs[best] " " $1 ":" $2 s }
      END { for (w = 0; w < n; w++) print jobs[w] }'
)
pids=()
for w in "${!lists[@]}"; do
  env "${replicates[@]}" MODELS="${lists[$w]}" TRAIN_DIR=training/zoo ID_SUFFIX=-"${SIZE}"px SIZE="$SIZE" NOISE_LEVEL=0.15 \
    NCA_LAB_THREADS=1 scripts/train-models.sh >> "training/zoo/logs/worker-$w.log" 2>&1 &
  pids+=($!)
  echo "train-zoo: worker $w:${lists[$w]}"
done
status=0
for pid in "${pids[@]}"; do wait "$pid" || status=1; done
((status == 0)) || exit 1
# The gate: every zoo model must grow its texture (nca-quality --strict exits 1 naming the ones
# that fail; RESEEDED above says what was done about one). Not for seed replicates: the study
# takes every seed as it falls (docs/results/README.md, "Pre-registration").
if [[ -z $SEEDS ]]; then
  models=()
  for t in $TEXTURES; do for s in euler heun rk4; do models+=("public/models/$t-$s-${SIZE}px"); done; done
  NCA_LAB_THREADS=$WORKERS tools/train_py/.venv/bin/nca-quality "${models[@]}" --strict --no-progress --out "training/zoo/quality-${SIZE}px"
fi
