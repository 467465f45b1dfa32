// `npm run bench`: steps/s of our WGSL engine, onnxruntime-web's WebGPU and wasm
// backends, and our CPU engine, for Euler, Heun and RK4 on 64/128/256 grids; in Node
// (our engines) and headless Chromium (all four). A script, not a test.
import { existsSync } from 'node:fs';
import { resolve } from 'node:path';
import { createServer } from 'vite';

const root = resolve(import.meta.dirname, '..');
const args = new Set(process.argv.slice(2));
// --sizes=64,128 limits the grids (default 64, 128, 256).
const sizesArg = process.argv.find((a) => a.startsWith('--sizes='));
const sizes = sizesArg ? sizesArg.slice(8).split(',').map(Number) : [64, 128, 256];
const modelDir = process.env.NCA_BENCH_MODEL ?? resolve(root, 'tests/fixtures/golden');
const ICDS = ['/usr/share/vulkan/icd.d/lvp_icd.x86_64.json', '/usr/lib/chromium/vk_swiftshader_icd.json'];
if (!process.env.VK_ICD_FILENAMES) {
  const icd = ICDS.find((p) => existsSync(p));
  if (icd) process.env.VK_ICD_FILENAMES = icd;
}

const rows = [];
const adapters = {};
const report = (row) => {
  rows.push(row);
  process.stderr.write(`  ${row.env.padEnd(8)} ${row.engine.padEnd(42)} ${row.solver.padEnd(6)} ${String(row.size).padStart(4)}  ${row.stepsPerSecond.toFixed(2)} steps/s\n`);
};

const server = await createServer({ root, configFile: resolve(root, 'vite.config.ts'), logLevel: 'error', server: { host: '127.0.0.1', port: 0, strictPort: false, hmr: false } });
try {
  if (!args.has('--browser-only')) {
    process.stderr.write(`node: ${modelDir}\n`);
    const mod = await server.ssrLoadModule('/bench/node-bench.ts');
    adapters.node = await mod.runNodeBench(modelDir, report, sizes);
  }
  if (!args.has('--node-only')) {
    await server.listen();
    const address = server.httpServer?.address();
    const port = typeof address === 'object' && address ? address.port : 5173;
    const { runBrowserBench } = await import('./browser-driver.mjs');
    const result = await runBrowserBench(`http://127.0.0.1:${port}`, modelDir, root, report, sizes);
    adapters.chromium = result.adapter;
  }
} finally {
  await server.close();
}

printTable(rows, adapters);

function printTable(rows, adapters) {
  const engines = [...new Set(rows.map((r) => `${r.env}|${r.engine}`))];
  const cols = [];
  for (const size of sizes) for (const solver of ['euler', 'heun', 'rk4']) cols.push({ size, solver });
  const head = ['env', 'engine', ...cols.map((c) => `${c.solver}@${c.size}`)];
  const lines = engines.map((key) => {
    const [env, engine] = key.split('|');
    const cells = cols.map((c) => {
      const r = rows.find((x) => x.env === env && x.engine === engine && x.size === c.size && x.solver === c.solver);
      return r ? fmt(r.stepsPerSecond) : '-';
    });
    return [env, engine, ...cells];
  });
  const widths = head.map((h, i) => Math.max(h.length, ...lines.map((l) => l[i].length)));
  const row = (cells) => `| ${cells.map((c, i) => (i < 2 ? c.padEnd(widths[i]) : c.padStart(widths[i]))).join(' | ')} |`;
  console.log('\nNCA steps per second (higher is better)');
  for (const [env, name] of Object.entries(adapters)) console.log(`  ${env} adapter: ${name}`);
  console.log(row(head));
  console.log(`|${widths.map((w, i) => (i < 2 ? '-'.repeat(w + 2) : `${'-'.repeat(w + 1)}:`)).join('|')}|`);
  for (const l of lines) console.log(row(l));
  const notes = [...new Set(rows.filter((r) => r.note).map((r) => `${r.engine}: ${r.note}`))];
  for (const n of notes) console.log(`  note: ${n}`);
  for (const size of sizes) {
    for (const solver of ['euler', 'heun', 'rk4']) {
      const ours = rows.find((r) => r.env === 'chromium' && r.engine.startsWith('ours: WGSL') && r.size === size && r.solver === solver);
      const ort = rows.find((r) => r.env === 'chromium' && r.engine.startsWith('ORT webgpu') && r.size === size && r.solver === solver);
      if (ours && ort) console.log(`  chromium ${solver}@${size}: WGSL engine / ORT webgpu = ${(ours.stepsPerSecond / ort.stepsPerSecond).toFixed(1)}x`);
    }
  }
}

function fmt(x) {
  return x >= 100 ? x.toFixed(0) : x >= 10 ? x.toFixed(1) : x.toFixed(2);
}
