#!/usr/bin/env bash
# Create tools/train_py/.venv and install the pinned Python dependencies; quick when done already.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
pkg="$root/tools/train_py"
venv="$pkg/.venv"
stamp="$venv/.installed-lock"
lock_hash="$(sha256sum "$pkg/requirements.lock" "$pkg/pyproject.toml" | sha256sum | cut -c1-16)"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$lock_hash" ]; then
  exit 0
fi
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
echo "installing Python dependencies from tools/train_py/requirements.lock (torch is large: a few minutes the first time)"
"$venv/bin/pip" install --quiet --disable-pip-version-check -r "$pkg/requirements.lock"
"$venv/bin/pip" install --quiet --disable-pip-version-check --no-deps -e "$pkg"
echo "$lock_hash" > "$stamp"
