#!/usr/bin/env bash
# Serve the demo page with the bundled models (http://127.0.0.1:5173 unless PORT is set),
# and the widget example at /examples/two-widgets.html (the widget module is built first).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-node.sh
npx vite build -c vite.widget.config.ts --logLevel warn
exec npx vite --host "${HOST:-127.0.0.1}" --port "${PORT:-5173}" --strictPort
