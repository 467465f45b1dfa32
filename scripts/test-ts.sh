#!/usr/bin/env bash
# The TypeScript runtime's tests: installs what they need (idempotently, quickly when
# already installed), lints, type-checks, then runs vitest. Nothing is downloaded while the
# tests run. Called by scripts/test.sh when present.
set -euo pipefail
cd "$(dirname "$0")/.."

# Node packages, pinned by package-lock.json: reinstalled only when the lock changed.
scripts/setup-node.sh

# A software Vulkan driver for Dawn (npm `webgpu`): the Vulkan loader plus SwiftShader,
# which Debian ships inside its chromium package. Without them the WebGPU engine would go
# untested, so a failed setup stops here, and a GPU test that finds no adapter fails.
# NCA_ALLOW_GPU_SKIP=1 is the explicit opt-out: setup failures are then warnings and the
# GPU suites are reported as skipped.
if ! scripts/setup-browser.sh; then
  if [[ ${NCA_ALLOW_GPU_SKIP:-} != 1 ]]; then
    echo "test-ts: no Vulkan loader or SwiftShader, so the GPU tests cannot run; set NCA_ALLOW_GPU_SKIP=1 to skip them" >&2
    exit 2
  fi
  echo "test-ts: no Vulkan loader or SwiftShader; NCA_ALLOW_GPU_SKIP=1, so the GPU tests will skip" >&2
fi
if [[ -z ${VK_ICD_FILENAMES:-} && -e /usr/lib/chromium/vk_swiftshader_icd.json ]]; then
  export VK_ICD_FILENAMES=/usr/lib/chromium/vk_swiftshader_icd.json
fi

# Lint and format check (Biome, biome.jsonc): `npm run format` fixes what it reports.
npx biome check .
npx tsc --noEmit -p tsconfig.json
npx vitest run "$@"
