// The npm package's size report (printed by scripts/package/build.sh): what a page downloads,
// gzipped, for the runtime alone and for the widget, without and with onnxruntime-web (which
// is fetched only when a CPU engine starts), and the tarball itself.
// Usage: node scripts/package/size-report.mjs PACKAGE_DIR TARBALL
import { readdirSync, readFileSync, statSync } from 'node:fs';
import { join } from 'node:path';
import { gzipSync } from 'node:zlib';
import { build } from 'vite';

const [pkg, tarball] = process.argv.slice(2);
if (pkg === undefined || tarball === undefined) throw new Error('usage: size-report.mjs PACKAGE_DIR TARBALL');

const gz = (bytes) => gzipSync(bytes, { level: 9 }).length;
const kb = (n) => `${(n / 1024).toFixed(1)} KiB`;

/** The minified bundle of one entry as a consumer's bundler would make it (onnxruntime-web left out). */
async function minified(entry) {
  const out = await build({
    configFile: false,
    logLevel: 'silent',
    build: {
      write: false,
      minify: true,
      target: 'es2022',
      lib: { entry, formats: ['es'], fileName: 'entry' },
      rollupOptions: { external: [/^onnxruntime-web(\/|$)/] },
    },
  });
  const chunks = (Array.isArray(out) ? out : [out]).flatMap((o) => o.output).filter((c) => c.type === 'chunk');
  const code = chunks.map((c) => c.code).join('');
  return { raw: Buffer.byteLength(code), gz: gz(code) };
}

const runtime = await minified(join(pkg, 'dist/lib/index.js'));
const widget = await minified(join(pkg, 'dist/lib/widget.js'));
const standalone = join(pkg, 'dist/standalone');
const files = readdirSync(standalone);
const ortChunk = files.find((f) => /^ort\..*\.js$/.test(f));
const ortWasm = files.find((f) => f.endsWith('.wasm'));
if (ortChunk === undefined || ortWasm === undefined) throw new Error(`${standalone}: no onnxruntime-web chunk or .wasm among ${files.join(', ')}`);
const ortJs = readFileSync(join(standalone, ortChunk));
const wasm = readFileSync(join(standalone, ortWasm));
const ort = { raw: ortJs.length + wasm.length, gz: gz(ortJs) + gz(wasm) };

const rows = [
  ['runtime (noise-nca)', runtime],
  ['widget (noise-nca/widget, with the runtime)', widget],
  ['onnxruntime-web (its wasm build: .js + .wasm)', ort],
  ['runtime + onnxruntime-web', { raw: runtime.raw + ort.raw, gz: runtime.gz + ort.gz }],
  ['widget + onnxruntime-web', { raw: widget.raw + ort.raw, gz: widget.gz + ort.gz }],
];
console.log('== npm package sizes (minified; gzip -9)');
for (const [name, s] of rows) console.log(`  ${name.padEnd(48)} ${kb(s.gz).padStart(11)} gzipped  (${kb(s.raw)})`);
console.log(`  ${'tarball'.padEnd(48)} ${kb(statSync(tarball).size).padStart(11)}          (${tarball})`);
