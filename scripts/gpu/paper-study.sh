#!/usr/bin/env bash
# On a GPU machine, from the repository root, with .gpu-carry/ from prepare-carry.sh: the seed
# paper's whole study (20 textures x Euler, Heun, RK4 x 3000 iterations at 128 px, trained as
# one batch per solver on CUDA, then the full evaluation protocol and Tables II-VI), resumable
# across calls: each call stops cleanly after BUDGET seconds (SIGINT; the checkpoints are at
# most 50 iterations old) and packs what the next call resumes from into OUT.
#   scripts/gpu/paper-study.sh OUT [BUDGET_SECONDS]     (PRESET and DEVICE override paper, cuda)
# Between calls on a fresh machine, unpack OUT/study.tgz into .gpu-carry/ here and carry it
# again (the pools stay behind, so such a resume is recorded as not bit-exact).
set -uo pipefail
cd "$(dirname "$0")/../.."
out=${1:?usage: paper-study.sh OUT [BUDGET_SECONDS]}
budget=${2:-540}
preset=${PRESET:-paper}
export PYTHONPATH=$PWD/tools/train_py NCA_LAB_CACHE=$PWD/.gpu-carry/cache PYTHONUNBUFFERED=1
study=.gpu-carry/study-$preset
mkdir -p "$out"
{ nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv 2> /dev/null || echo "no nvidia-smi"; date -u; } > "$out/machine.txt"
start=$SECONDS
timeout -s INT -k 60 "$budget" python3 -m nca_lab study --preset "$preset" --device "${DEVICE:-cuda}" \
  --textures-dir .gpu-carry/textures --out "$study" --no-progress > "$out/study.log" 2>&1
rc=$?
echo "nca-study exit $rc after $((SECONDS - start)) s (124: stopped at the budget; call again to go on)" | tee -a "$out/study.log"
tar czf "$out/study.tgz" --exclude='pool*.pt' --exclude='*.tmp' --exclude=images -C .gpu-carry "study-$preset"
[[ -d $study/eval/images ]] && tar czf "$out/images.tgz" -C .gpu-carry "study-$preset/eval/images"
exit 0
