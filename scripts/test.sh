#!/usr/bin/env bash
# Every test of the project: Python (PyTorch reference, training, study, the wheel), then
# TypeScript, GPU, browser, and the npm package's consumer tests. Installs what it needs on a
# fresh machine; quick when everything is installed.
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
echo "== Consumer tests (the npm package installed by a project outside the repository)"
scripts/package/test-consumer.sh
