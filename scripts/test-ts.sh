#!/usr/bin/env bash
# The TypeScript runtime's tests: installs what they need (idempotently, quickly when
# already installed), lints, type-checks, then runs vitest. Nothing is downloaded while the
# tests run. Called by scripts/test.sh when present.
set -euo pipefail
cd "$(dirname "$0")/.."

# Node packages, pinned by package-lock.json: reinstalled only when the lock changed.
scripts/setup-node.sh

# A software Vulkan driver for Dawn (npm `webgpu`): the Vulkan loader plus SwiftShader,
# which Debian ships inside its chromium package. Without them the GPU tests skip.
need=()
[[ -e /usr/lib/x86_64-linux-gnu/libvulkan.so.1 ]] || need+=(libvulkan1)
[[ -e /usr/lib/chromium/vk_swiftshader_icd.json ]] || need+=(chromium)
if ((${#need[@]})); then
  if [[ $(id -u) == 0 ]] && command -v apt-get > /dev/null; then
    echo "test-ts: apt-get install ${need[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq > /dev/null
    apt-get install -y -qq --no-install-recommends "${need[@]}" > /dev/null
  else
    echo "test-ts: cannot install ${need[*]} (not root or no apt-get); GPU tests will skip"
  fi
fi
if [[ -z ${VK_ICD_FILENAMES:-} && -e /usr/lib/chromium/vk_swiftshader_icd.json ]]; then
  export VK_ICD_FILENAMES=/usr/lib/chromium/vk_swiftshader_icd.json
fi

# Lint and format check (Biome, biome.jsonc): `npm run format` fixes what it reports.
npx biome check .
npx tsc --noEmit -p tsconfig.json
npx vitest run "$@"
