#!/usr/bin/env bash
# Every test of the project: Python (PyTorch reference, training, study), then TypeScript, GPU
# and browser. Installs what it needs on a fresh machine; quick when everything is installed.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
scripts/setup-python.sh
echo "== Python tests (tools/train_py)"
tools/train_py/.venv/bin/python -m pytest tools/train_py/tests -q -p no:cacheprovider
echo "== TypeScript and GPU tests (vitest)"
scripts/test-ts.sh
echo "== Browser tests (Playwright, headless chromium)"
scripts/test-e2e.sh
