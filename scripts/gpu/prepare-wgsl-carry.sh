#!/usr/bin/env bash
# Here, before a GPU machine that has no Node and no network: writes .gpu-carry-wgsl/
# (git-ignored) with all that scripts/gpu/bench-wgsl.sh needs there besides the repository:
#   bench-wgsl.mjs                bench/gpu/wgsl-bench.ts and the runtime it imports, one ES
#                                 module (scripts/gpu/bundle-wgsl-bench.mjs, esbuild from vite)
#   dist/linux-x64/dawn.node.xz   Dawn's Node addon of the npm package webgpu (xz: 21 MB raw,
#                                 unpacked beside the bundle, where the bundled package looks)
#   node.xz                       this machine's Node binary (xz -T2 -9), x86-64, glibc >= 2.28
#   deb/libvulkan1_*.deb          Debian's Vulkan loader, for a machine without libvulkan.so.1
#                                 (fetched with apt-get download as the device notes describe;
#                                 skipped with a warning when apt cannot fetch it)
#   MANIFEST                      versions, the commit and sha256 sums
# Carry `.gpu-carry-wgsl` with the device call that runs bench-wgsl.sh. Takes about a minute
# (xz -9 of the 99 MB Node binary on two cores).
set -euo pipefail
cd "$(dirname "$0")/../.."
dest=.gpu-carry-wgsl
[ "$(uname -m)" = x86_64 ] || { echo "prepare-wgsl-carry: the GPU machine is x86-64; this machine's node is $(uname -m)" >&2; exit 1; }
node_bin=$(command -v node)
dawn=node_modules/webgpu/dist/linux-x64/dawn.node
[ -f "$dawn" ] || { echo "prepare-wgsl-carry: $dawn is missing: run npm ci first" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/dist/linux-x64" "$tmp/deb"

node scripts/gpu/bundle-wgsl-bench.mjs "$tmp/bench-wgsl.mjs"
xz -T2 -9 -c "$dawn" >"$tmp/dist/linux-x64/dawn.node.xz"
# xz -9 of Node takes minutes here: a node.xz of the same binary (its sha256 in MANIFEST) is kept.
node_sha=$(sha256sum "$node_bin" | cut -d' ' -f1)
if [ -f "$dest/node.xz" ] && grep -qx "node-binary-sha256 $node_sha" "$dest/MANIFEST" 2>/dev/null; then
  cp "$dest/node.xz" "$tmp/node.xz"
else
  xz -T2 -9 -c "$node_bin" >"$tmp/node.xz"
fi

# The Vulkan loader as a .deb for amd64 (apt lists in /tmp, so the host's own stay as they are).
apt_opts=(-oAPT::Sandbox::User=root -oAPT::Architecture=amd64 -oAPT::Architectures=amd64 -oDir::State::Lists=/tmp/amd64-lists)
mkdir -p /tmp/amd64-lists/partial
if apt-get "${apt_opts[@]}" -qq update && (cd "$tmp/deb" && apt-get "${apt_opts[@]}" -qq download libvulkan1); then
  echo "fetched $(ls "$tmp/deb")"
else
  echo "prepare-wgsl-carry: warning: could not fetch libvulkan1; bench-wgsl.sh will need the machine's own libvulkan.so.1" >&2
fi

{
  echo "written $(date -u +%Y-%m-%dT%H:%M:%SZ) at commit $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- src bench shaders || echo ' (src, bench or shaders modified)')"
  echo "node $("$node_bin" --version) from $node_bin"
  echo "node-binary-sha256 $node_sha"
  echo "webgpu (dawn.node) $(node -p 'require("./node_modules/webgpu/package.json").version')"
  (cd "$tmp" && sha256sum bench-wgsl.mjs node.xz dist/linux-x64/dawn.node.xz deb/*.deb 2>/dev/null) || true
} >"$tmp/MANIFEST"
rm -rf "$dest"
mkdir -p "$dest"
cp -r "$tmp"/. "$dest"/
cat "$dest/MANIFEST"
du -sh "$dest"
echo "with the repository's working tree: $(( ($(du -sb "$dest" | cut -f1) + $( (git ls-files -z; git ls-files -z --others --exclude-standard) | du -cb --files0-from=- 2>/dev/null | tail -1 | cut -f1)) / 1048576 )) MiB of the 64 MiB a device call carries"
