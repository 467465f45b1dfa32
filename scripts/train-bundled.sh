#!/usr/bin/env bash
# Train (or resume) the demo's bundled models at 128 px and export each into public/models,
# listed in public/models/manifest.json. Resumable: rerun after a stop; finished models are
# skipped. Progress lives in training/bundled/<id>/ (checkpoint.pt is small enough to commit;
# pool.pt is not, so a resume on another machine continues from a fresh pool and says so).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-python.sh
bin=tools/train_py/.venv/bin
iterations=${ITERATIONS:-1000}
# The protocol's MultiStepLR milestones (1000, 2000 of 3000) scaled to the run's length.
milestones="$((iterations / 3)) $((2 * iterations / 3))"
models=${MODELS:-"bubbly_0101:euler bubbly_0101:rk4 honeycombed_0061:rk4 banded_0037:rk4"}
for spec in $models; do
  texture=${spec%%:*}
  solver=${spec##*:}
  id=$texture-$solver
  dir=training/bundled/$id
  if [[ -f public/models/$id/model.json ]]; then
    echo "train-bundled: $id already exported"
    continue
  fi
  resume=()
  [[ -f $dir/checkpoint.pt ]] && resume=(--resume)
  # shellcheck disable=SC2086  # milestones is two numbers
  "$bin/nca-train" "../shared/textures/$texture.jpg" --solver "$solver" --iterations "$iterations" \
    --lr-milestones $milestones --checkpoint-every 25 --out-dir "$dir" --no-progress "${resume[@]}"
  "$bin/nca-export" "$dir/export" --out "public/models/$id" --textures-dir ../shared/textures \
    --manifest public/models/manifest.json
done
