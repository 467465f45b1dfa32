#!/usr/bin/env bash
# On a GPU machine (an NVIDIA GPU with a Vulkan-capable driver, Python 3.12 with PyTorch; no
# Node, no network), from the repository root, with .gpu-carry-wgsl carried (written here by
# scripts/gpu/prepare-wgsl-carry.sh):   scripts/gpu/bench-wgsl.sh OUT
# 1. unpacks the carried Node binary and Dawn's dawn.node into a temporary folder;
# 2. runs the WGSL engine in that Node through Dawn on the Vulkan driver (bench/gpu/wgsl-bench.ts,
#    bundled): the golden fixtures on that adapter (max abs error <= 1e-4), then steps/s for
#    Euler, Heun and RK4 at each size with the fraction of the fp32 roofline;
# 3. runs the same field in PyTorch on CUDA as the reference (bench/gpu/torch_reference.py), with
#    the ratio WGSL / PyTorch;
# and writes OUT/bench-wgsl.md (the tables), OUT/bench-wgsl.log, OUT/wgsl.json, OUT/torch.json.
# About 1 to 2 minutes on a GPU; each part has a deadline and a timeout, 7.5 minutes at most.
#
# Vulkan. Dawn dlopens the loader libvulkan.so.1, which reads the driver's ICD manifest.
# - Loader: the machine's when ldconfig knows libvulkan.so.1; else the carried Debian
#   .gpu-carry-wgsl/deb/libvulkan1_*.deb, unpacked with dpkg -x into the temporary folder and put
#   on LD_LIBRARY_PATH. (The device notes' recipe for loaders carries .gl/*.deb, fetched with
#   `apt-get download libvulkan1 ...`, and runs `for f in .gl/*.deb; do dpkg -x $f /; done;
#   ldconfig` first; this does that for the Vulkan loader alone, without writing to /.)
# - Driver: VK_DRIVER_FILES or VK_ICD_FILENAMES when set (the local test sets SwiftShader's);
#   else the first nvidia_icd.json in /usr/share/vulkan/icd.d, /etc/vulkan/icd.d and
#   /usr/local/nvidia/share/vulkan/icd.d (the device notes: if no driver is found, export
#   VK_DRIVER_FILES=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json), exported as both.
#
# Environment: SIZES (default "256 512 1024"); NCA_PEAK_TFLOPS (fp32 peak, default the H100
# SXM's 66.9, bench/gpu/roofline.ts); BUDGET_MS (timed ms per cell, default 1500); PYTHON
# (default python3); TORCH_DEVICE (auto|cuda|cpu, default auto: the CPU, saying so, without
# CUDA); CARRY (default .gpu-carry-wgsl); CARRIED_LOADER=1 uses the carried loader even where
# the machine has one (to test that path).
# Local test on SwiftShader (docs/benchmarks.md, "On a real GPU"):
#   VK_ICD_FILENAMES=/usr/lib/chromium/vk_swiftshader_icd.json SIZES="64 128" \
#     PYTHON=tools/train_py/.venv/bin/python scripts/gpu/bench-wgsl.sh /tmp/bench-wgsl
set -uo pipefail
cd "$(dirname "$0")/../.."
out=${1:?usage: scripts/gpu/bench-wgsl.sh OUT}
carry=${CARRY:-.gpu-carry-wgsl}
sizes=${SIZES:-256 512 1024}
budget_ms=${BUDGET_MS:-1500}
python=${PYTHON:-python3}
mkdir -p "$out"
md=$out/bench-wgsl.md
logf=$out/bench-wgsl.log
: >"$logf"
rm -f "$out/wgsl.json" "$out/torch.json"
log() { echo "bench-wgsl: $*" | tee -a "$logf" >&2; }
for f in bench-wgsl.mjs node.xz dist/linux-x64/dawn.node.xz; do
  [ -f "$carry/$f" ] || { log "$carry/$f is missing: run scripts/gpu/prepare-wgsl-carry.sh here and carry $carry"; exit 1; }
done

# xz, or Python's lzma where the machine has no xz.
unxz_to() {
  if command -v xz >/dev/null; then xz -dc "$1" >"$2"; else "$python" -c 'import lzma, shutil, sys; shutil.copyfileobj(lzma.open(sys.argv[1]), open(sys.argv[2], "wb"))' "$1" "$2"; fi
}
work=$(mktemp -d "${TMPDIR:-/tmp}/nca-wgsl.XXXXXX")
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/dist/linux-x64"
cp "$carry/bench-wgsl.mjs" "$work/"
unxz_to "$carry/dist/linux-x64/dawn.node.xz" "$work/dist/linux-x64/dawn.node" && unxz_to "$carry/node.xz" "$work/node" || { log "could not unpack the carried files"; exit 1; }
chmod +x "$work/node"
node_version=$("$work/node" --version) || { log "the carried Node does not run here"; exit 1; }
log "node $node_version (unpacked from $carry/node.xz to $work/node)"

# The Vulkan loader. (PyTorch later runs with the library path it was given, not this one.)
orig_ld=${LD_LIBRARY_PATH:-}
if [ "${CARRIED_LOADER:-0}" != 1 ] && ldconfig -p 2>/dev/null | grep -q 'libvulkan\.so\.1 '; then
  loader="the machine's ($(ldconfig -p | grep -m1 'libvulkan\.so\.1 ' | sed 's/.*=> //'))"
else
  deb=$(ls "$carry"/deb/libvulkan1_*.deb 2>/dev/null | head -1)
  if [ -n "$deb" ] && command -v dpkg >/dev/null; then
    dpkg -x "$deb" "$work/vk"
    libdir=$(dirname "$(find "$work/vk" -name 'libvulkan.so.1*' | head -1)")
    export LD_LIBRARY_PATH=$libdir${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
    loader="carried $(basename "$deb") (on LD_LIBRARY_PATH)"
  else
    loader="none found (no libvulkan.so.1, no carried .deb or no dpkg): Dawn will find no Vulkan adapter"
  fi
fi
# The driver's libraries, where the NVIDIA container layout keeps them apart.
for d in /usr/local/nvidia/lib64 /usr/local/nvidia/lib; do
  [ -d "$d" ] && export LD_LIBRARY_PATH=${LD_LIBRARY_PATH:+$LD_LIBRARY_PATH:}$d
done
# The Vulkan driver (ICD).
if [ -z "${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-}" ]; then
  for f in /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json; do
    if [ -f "$f" ]; then
      export VK_DRIVER_FILES=$f VK_ICD_FILENAMES=$f
      break
    fi
  done
fi
icd=${VK_DRIVER_FILES:-${VK_ICD_FILENAMES:-none found: the loader searches its default folders}}
log "Vulkan loader: $loader; driver: $icd"

if [ -n "${NCA_PEAK_TFLOPS:-}" ]; then peak_text="$NCA_PEAK_TFLOPS TFLOP/s (NCA_PEAK_TFLOPS)"; else peak_text="66.9 TFLOP/s (the H100 SXM default)"; fi
gpu_line=$(nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader 2>/dev/null | head -1)
{
  echo "# WGSL engine on a GPU: scripts/gpu/bench-wgsl.sh"
  echo
  echo "- run $(date -u +%Y-%m-%dT%H:%M:%SZ) on ${HOSTNAME:-an unnamed host}; GPU (nvidia-smi): ${gpu_line:-none reported}"
  echo "- carried: $(head -1 "$carry/MANIFEST" 2>/dev/null); $(grep -m1 '^webgpu' "$carry/MANIFEST" 2>/dev/null)"
  echo "- Node $node_version (the carried binary); Vulkan loader: $loader; driver: $icd"
  echo "- sizes: $sizes; fp32 peak: $peak_text"
  echo
} >"$md"

status=0
log "WGSL engine (Node + Dawn)"
timeout 270 "$work/node" "$work/bench-wgsl.mjs" --fixtures tests/fixtures --sizes "$sizes" --budget-ms "$budget_ms" --deadline-s 200 --json "$out/wgsl.json" \
  2>&1 >"$work/wgsl.md" | tee -a "$logf" >&2
rc=${PIPESTATUS[0]}
cat "$work/wgsl.md" >>"$md"
case $rc in
  0) wgsl="ran; golden PASS" ;;
  2) wgsl="ran; golden FAIL"; status=2 ;;
  124) wgsl="timed out after 270 s"; status=1 ;;
  *) wgsl="failed (exit $rc; see bench-wgsl.log)"; status=1 ;;
esac
[ $rc -eq 0 ] || [ $rc -eq 2 ] || printf '\n**WGSL benchmark %s**\n' "$wgsl" >>"$md"
log "WGSL engine: $wgsl"

echo >>"$md"
log "PyTorch reference ($python)"
LD_LIBRARY_PATH=$orig_ld PYTHONPATH=$PWD/tools/train_py PYTHONUNBUFFERED=1 timeout 170 "$python" bench/gpu/torch_reference.py --fixtures tests/fixtures --sizes "$sizes" \
  --budget-s "$(awk "BEGIN { print $budget_ms / 1000 }")" --deadline-s 120 --device "${TORCH_DEVICE:-auto}" --wgsl-json "$out/wgsl.json" --json "$out/torch.json" \
  2>&1 >"$work/torch.md" | tee -a "$logf" >&2
rc=${PIPESTATUS[0]}
cat "$work/torch.md" >>"$md"
case $rc in
  0) torch_status="ran" ;;
  124) torch_status="timed out after 170 s"; status=1 ;;
  *) torch_status="failed (exit $rc; see bench-wgsl.log)"; status=1 ;;
esac
[ $rc -eq 0 ] || printf '\n**PyTorch reference %s**\n' "$torch_status" >>"$md"
log "PyTorch reference: $torch_status"
printf '\nWGSL: %s. PyTorch: %s.\n' "$wgsl" "$torch_status" >>"$md"
log "tables in $md"
exit $status
