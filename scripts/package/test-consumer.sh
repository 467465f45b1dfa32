#!/usr/bin/env bash
# The consumer tests of the npm package: a tiny project in a scratch folder outside the
# repository (tests/consumer/project) installs the packed tarball offline (from the tarball and
# the npm cache that scripts/setup-node.sh filled), then
#   - type-checks its TypeScript (loadModel, createEngine, the widget's element type, and an import of
#     every name the package's JavaScript exports) with tsc --noEmit,
#   - builds with vite, and Playwright (Debian's chromium) sees its pages grow a texture from a
#     model folder the project serves itself, on both engines, built and on vite's dev server
#     (tests/consumer/consumer.spec.ts),
#   - runs the CPU engine in plain Node from the installed package (cpu-node.mjs).
# KEEP=1 keeps the scratch folder and prints its path.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
scripts/setup-node.sh
[[ -n ${CHROMIUM:-} ]] || scripts/setup-browser.sh
echo "== npm package (scripts/package/build.sh)"
tarball="$root/$(scripts/package/build.sh | tee /dev/stderr | tail -n 1)"
scratch=$(mktemp -d "${TMPDIR:-/tmp}/noise-nca-consumer.XXXXXX")
if [[ -n ${KEEP:-} ]]; then echo "consumer project kept in $scratch"; else trap 'rm -rf "$scratch"' EXIT; fi
cp -r tests/consumer/project/. "$scratch/"
echo "== what the tarball holds (scripts/package/check-tarball.mjs)"
node scripts/package/check-tarball.mjs "$tarball" "$scratch/src/all-exports.ts"
model=public/models/bubbly_0101-rk4-64px
mkdir -p "$scratch/public/models" "$scratch/public/ort-hosted"
cp -r "$model" "$scratch/public/models/demo"
# Offline, npm can only install versions whose tarballs the cache holds, and it holds them by
# this repository's lock (npm ci), not by registry listings: so the project asks for the same
# typescript and vite versions as that lock, and starts from a copy of it, which npm install
# prunes to what the project needs (the tarball's dependencies are the runtime's, in it too).
node -e '
  const [dir, tarball] = process.argv.slice(1);
  const fs = require("node:fs");
  const dev = require("./package.json").devDependencies;
  const project = JSON.parse(fs.readFileSync(`${dir}/package.json`, "utf8"));
  project.dependencies = { "noise-nca": `file:${tarball}` };
  project.devDependencies = { typescript: dev.typescript, vite: dev.vite };
  fs.writeFileSync(`${dir}/package.json`, JSON.stringify(project, null, 2) + "\n");
' "$scratch" "$tarball"
cp package-lock.json "$scratch/"
echo "== consumer: npm install --offline (in $scratch)"
(cd "$scratch" && npm install --offline --no-audit --no-fund --loglevel=error)
cp "$scratch/node_modules/onnxruntime-web/dist/ort-wasm-simd-threaded.wasm" "$scratch/public/ort-hosted/"
cp -r "$scratch/node_modules/noise-nca/dist/standalone" "$scratch/public/noise-nca"
echo "== consumer: tsc --noEmit"
(cd "$scratch" && npx tsc --noEmit -p tsconfig.json)
echo "== consumer: vite build"
(cd "$scratch" && npx vite build --logLevel warn)
echo "== consumer: the CPU engine in Node"
node_out=$(cd "$scratch" && node cpu-node.mjs public/models/demo)
echo "$node_out"
node -e '
  const r = JSON.parse(process.argv[1]);
  const bad = [];
  if (r.backend !== "cpu") bad.push(`backend ${r.backend}`);
  if (r.steps !== 32) bad.push(`${r.steps} steps, not 32`);
  if (r.finite !== r.values) bad.push(`${r.values - r.finite} non-finite values`);
  if (r.changed < r.values / 2) bad.push(`only ${r.changed} of ${r.values} values changed`);
  if (bad.length) { console.error(`cpu-node.mjs: ${bad.join("; ")}`); process.exit(1); }
' "$node_out"
free_port() { node -e "const s=require('net').createServer().listen(0,'127.0.0.1',()=>{console.log(s.address().port);s.close()})"; }
export CONSUMER_DIR=$scratch CONSUMER_PORT=${CONSUMER_PORT:-$(free_port)} CONSUMER_DEV_PORT=${CONSUMER_DEV_PORT:-$(free_port)}
echo "== consumer: Playwright (vite preview of the built project on port $CONSUMER_PORT, its dev server on $CONSUMER_DEV_PORT)"
npx playwright test -c tests/consumer/playwright.config.ts "$@"
