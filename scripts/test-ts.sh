#!/usr/bin/env bash
# The TypeScript runtime's tests: installs what they need (idempotently, quickly when
# already installed), lints, type-checks, then runs vitest. Nothing is downloaded while the
# tests run. Called by scripts/test.sh when present.
set -euo pipefail
cd "$(dirname "$0")/.."

# Node packages, pinned by package-lock.json: reinstalled only when the lock changed.
scripts/setup-node.sh

# A software Vulkan driver for Dawn (npm `webgpu`): the Vulkan loader plus SwiftShader,
# which Debian ships inside its chromium package. Where they cannot be installed the GPU
# tests skip.
scripts/setup-browser.sh || echo "test-ts: no Vulkan loader or SwiftShader; GPU tests will skip"
if [[ -z ${VK_ICD_FILENAMES:-} && -e /usr/lib/chromium/vk_swiftshader_icd.json ]]; then
  export VK_ICD_FILENAMES=/usr/lib/chromium/vk_swiftshader_icd.json
fi

# Lint and format check (Biome, biome.jsonc): `npm run format` fixes what it reports.
npx biome check .
npx tsc --noEmit -p tsconfig.json
npx vitest run "$@"
