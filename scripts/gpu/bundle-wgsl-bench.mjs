// Bundles bench/gpu/wgsl-bench.ts and the runtime it imports into one ES module for Node
// (scripts/gpu/prepare-wgsl-carry.sh): node scripts/gpu/bundle-wgsl-bench.mjs OUTFILE.
// esbuild is the one vite depends on (pinned in package-lock.json). WGSL files imported with
// ?raw become strings, as vite makes them. onnxruntime-web (the CPU engine's
// onnxruntime-web/wasm) stays external: the CPU engine imports it only when it starts,
// which the WGSL benchmark never does. The bundled `webgpu` package loads dawn.node from
// dist/linux-x64/ beside the bundle.
import { readFile } from 'node:fs/promises';
import { dirname, resolve } from 'node:path';
import { build } from 'esbuild';

const outfile = process.argv[2];
if (!outfile) {
  console.error('usage: node scripts/gpu/bundle-wgsl-bench.mjs OUTFILE');
  process.exit(2);
}
const root = resolve(import.meta.dirname, '..', '..');

const rawText = {
  name: 'raw-text',
  setup(b) {
    b.onResolve({ filter: /\?raw$/ }, (args) => ({ path: resolve(args.resolveDir, args.path.slice(0, -4)), namespace: 'raw-text' }));
    b.onLoad({ filter: /.*/, namespace: 'raw-text' }, async (args) => ({ contents: await readFile(args.path, 'utf8'), loader: 'text', resolveDir: dirname(args.path) }));
  },
};

const result = await build({
  absWorkingDir: root,
  entryPoints: ['bench/gpu/wgsl-bench.ts'],
  outfile,
  bundle: true,
  platform: 'node',
  format: 'esm',
  target: 'node20',
  external: ['onnxruntime-web', 'onnxruntime-web/wasm'],
  plugins: [rawText],
  legalComments: 'none',
  logLevel: 'warning',
  metafile: true,
});
const inputs = Object.keys(result.metafile.inputs);
console.log(`bundled ${inputs.length} modules into ${outfile}`);
