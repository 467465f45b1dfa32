#!/usr/bin/env bash
# Train (or resume) a list of models and export each into EXPORT_DIR (default public/models), listed
# in EXPORT_DIR/manifest.json. Resumable: rerun after a stop; exported models are skipped.
# Used by train-bundled.sh and train-zoo.sh, which set the variables below.
#
#   MODELS       "texture:solver[:seed] ..." (texture = file stem in data/textures; seed:
#                given, it is nca-train's --seed (else nca-train's default); a model given one keeps its id but
#                trains in TRAIN_DIR/<id>-seed<seed>, so a retrain never resumes the first run)
#   SEED_IN_ID   1: a seeded model's id is <id>-seed<seed> (a replicate beside the seed-0 model, not
#                a retrain that replaces it); it trains in TRAIN_DIR/<that id> all the same
#   EXPORT_DIR   where model folders and their manifest.json go (default public/models, the demo's;
#                seed replicates go to public/models/replicates, out of the demo's picker)
#   TRAIN_DIR    where progress lives: TRAIN_DIR/<id>/checkpoint.pt (small enough to commit;
#                its pool (pool-<iteration>.pt) is not, so a resume on another machine starts from a
#                fresh pool and says so)
#   ID_SUFFIX    appended to "<texture>-<solver>" to form the model id (default: none)
#   ITERATIONS   optimiser steps (default 1000); the protocol's MultiStepLR milestones
#                (1000 and 2000 of 3000) are scaled to it
#   SIZE         target and training-state side in px (default 128)
#   NOISE_LEVEL  seed noise amplitude (default: nca-train's)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-python.sh
bin=tools/train_py/.venv/bin
: "${MODELS:?set MODELS to \"texture:solver ...\"}"
: "${TRAIN_DIR:?set TRAIN_DIR}"
iterations=${ITERATIONS:-1000}
export_dir=${EXPORT_DIR:-public/models}
size=${SIZE:-128}
milestones="$((iterations / 3)) $((2 * iterations / 3))"
noise=()
[[ -n ${NOISE_LEVEL:-} ]] && noise=(--noise-level "$NOISE_LEVEL")
for spec in $MODELS; do
  IFS=: read -r texture solver seed <<< "$spec"
  id=$texture-$solver${ID_SUFFIX:-}
  dir=$TRAIN_DIR/$id${seed:+-seed$seed}
  [[ ${SEED_IN_ID:-} == 1 ]] && id=$id${seed:+-seed$seed}
  seed_flag=()
  [[ -n $seed ]] && seed_flag=(--seed "$seed")
  if [[ -f $export_dir/$id/model.json ]]; then
    echo "train-models: $id already exported"
    continue
  fi
  resume=()
  [[ -f $dir/checkpoint.pt ]] && resume=(--resume)
  # shellcheck disable=SC2086  # milestones is two numbers
  "$bin/nca-train" "data/textures/$texture.jpg" --solver "$solver" --iterations "$iterations" \
    --image-size "$size" --seed-size "$size" "${noise[@]}" \
    --lr-milestones $milestones "${seed_flag[@]}" --checkpoint-every 25 --out-dir "$dir" --no-progress "${resume[@]}"
  # flock: parallel workers (train-zoo.sh) share manifest.json, which nca-export rewrites.
  mkdir -p "$export_dir"
  flock "$export_dir/.manifest.lock" "$bin/nca-export" "$dir/export" --out "$export_dir/$id" --textures-dir data/textures \
    --manifest "$export_dir/manifest.json"
done
