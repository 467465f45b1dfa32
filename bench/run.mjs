// `npm run bench`: steps/s of our WGSL engine, onnxruntime-web's WebGPU and wasm
// backends, and our CPU engine, for Euler, Heun and RK4 on 64/128/256 grids; in Node
// (our engines) and headless Chromium (all four). The CPU engine is timed in three
// configurations (one thread, two threads, and the legacy engine), interleaved
// in slices so that other load on the machine hits them alike. A script, not a test.
//   --node-only, --browser-only, --cpu-only (only the CPU engine comparison),
//   --sizes=64,128 (default 64,128,256), --rounds=N (slices per CPU configuration, default 9),
//   --out=PATH (default docs/benchmarks/engines-latest.md), --no-write (print only)
import { existsSync } from 'node:fs';
import { cpus, loadavg } from 'node:os';
import { resolve } from 'node:path';
import { createServer } from 'vite';
import { writeBenchReport } from './report.mjs';

const root = resolve(import.meta.dirname, '..');
const args = new Set(process.argv.slice(2));
const option = (name, fallback) => {
  const a = process.argv.find((x) => x.startsWith(`--${name}=`));
  return a ? a.slice(name.length + 3) : fallback;
};
const sizes = option('sizes', '64,128,256').split(',').map(Number);
const rounds = Number(option('rounds', '9'));
const cpuOnly = args.has('--cpu-only');
const out = resolve(root, option('out', 'docs/benchmarks/engines-latest.md'));
const started = new Date();
const modelDir = process.env.NCA_BENCH_MODEL ?? resolve(root, 'tests/fixtures/golden');
const ICDS = ['/usr/share/vulkan/icd.d/lvp_icd.x86_64.json', '/usr/lib/chromium/vk_swiftshader_icd.json'];
if (!process.env.VK_ICD_FILENAMES) {
  const icd = ICDS.find((p) => existsSync(p));
  if (icd) process.env.VK_ICD_FILENAMES = icd;
}

const rows = [];
const adapters = {};
// The thread count each CPU configuration got (and why) goes into the printed summary too.
const threadLines = [];
const log = (line) => {
  if (/ threads \d+: /.test(line)) threadLines.push(line.trim());
  process.stderr.write(`${line}\n`);
};
const report = (row) => {
  rows.push(row);
  log(`  ${row.env.padEnd(8)} ${row.engine.padEnd(52)} ${row.solver.padEnd(6)} ${String(row.size).padStart(4)}  ${row.stepsPerSecond.toFixed(2)} steps/s`);
};
const averages = () => loadavg().map((x) => x.toFixed(2));
const load = () => `load average ${averages().join(' ')} on ${cpus().length} cores`;
const loadBefore = load();
const t0 = performance.now();

const server = await createServer({ root, configFile: resolve(root, 'vite.config.ts'), logLevel: 'error', server: { host: '127.0.0.1', port: 0, strictPort: false, hmr: false } });
try {
  const measure = await server.ssrLoadModule('/bench/measure.ts');
  if (!args.has('--browser-only')) {
    log(`node: ${modelDir}`);
    const mod = await server.ssrLoadModule('/bench/node-bench.ts');
    adapters.node = await mod.runNodeBench(modelDir, report, { sizes, rounds, cpuOnly, log });
  }
  if (!args.has('--node-only')) {
    await server.listen();
    const address = server.httpServer?.address();
    const port = typeof address === 'object' && address ? address.port : 5173;
    const configs = await server.ssrLoadModule('/bench/cpu-configs.ts');
    const { runBrowserBench } = await import('./browser-driver.mjs');
    const result = await runBrowserBench({ origin: `http://127.0.0.1:${port}`, modelDir, root, report, log, sizes, rounds, cpuOnly, measure, configs });
    adapters.chromium = result.adapter;
  }
} finally {
  await server.close();
}

const summary = [];
summarise(rows, adapters, (line) => {
  summary.push(line);
  console.log(line);
});
if (!args.has('--no-write')) {
  const command = ['node bench/run.mjs', ...process.argv.slice(2)].join(' ');
  log(`wrote ${writeBenchReport(out, { title: 'Engine benchmark: steps per second', command, started, lines: summary })}`);
}

/** The table and its notes, line by line, to `print`. */
function summarise(rows, adapters, print) {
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
  print('NCA steps per second (higher is better)');
  for (const [env, name] of Object.entries(adapters)) print(`  ${env} adapter: ${name}`);
  print(row(head));
  print(`|${widths.map((w, i) => (i < 2 ? '-'.repeat(w + 2) : `${'-'.repeat(w + 1)}:`)).join('|')}|`);
  for (const l of lines) print(row(l));
  const notes = [...new Set(rows.filter((r) => r.note).map((r) => `${r.engine}: ${r.note}`))];
  for (const n of notes) print(`  note: ${n}`);
  print(`  ${loadBefore} at the start, ${load()} at the end (${((performance.now() - t0) / 1000).toFixed(0)} s)`);
  for (const line of threadLines) print(`  ${line}`);
  print('  CPU engine rows: the median of interleaved slices. Against the legacy engine, same run: the median');
  print('  of the per-round ratios (adjacent slices, so under the same load; interquartile range), and the ratio of best slices:');
  const before = (env) => rows.filter((r) => r.env === env && r.engine.includes('legacy CPU engine'));
  for (const env of ['node', 'chromium']) {
    for (const b of before(env)) {
      const now = rows.filter((r) => r.env === env && r.engine.startsWith('ours: CPU engine (') && r.size === b.size && r.solver === b.solver);
      const parts = now.map((r) => {
        const label = r.engine.replace(/^ours: CPU engine \(ORT wasm build, /, '').replace(/\)$/, '');
        const ratios = (r.samples ?? []).map((x, i) => x / (b.samples?.[i] ?? Number.NaN)).sort((x, y) => x - y);
        const q = (f) => ratios[Math.min(ratios.length - 1, Math.floor(f * ratios.length))];
        const best = Math.max(...(r.samples ?? [r.stepsPerSecond])) / Math.max(...(b.samples ?? [b.stepsPerSecond]));
        return `${label} ${q(0.5).toFixed(2)}x (${q(0.25).toFixed(2)}-${q(0.75).toFixed(2)}), best ${best.toFixed(2)}x`;
      });
      if (parts.length) print(`    ${env} ${b.solver}@${b.size}: ${parts.join('; ')}`);
    }
  }
  // The pre-rewrite reference figures (steps/s at 128 px before it, chromium): a fixed yardstick,
  // fair only on the machine and load they were measured under.
  const REFERENCE = { euler: 67, rk4: 16 };
  for (const [solver, ref] of Object.entries(REFERENCE)) {
    const now = rows.filter((r) => r.env === 'chromium' && r.engine.startsWith('ours: CPU engine (') && r.size === 128 && r.solver === solver);
    for (const r of now) print(`  chromium ${solver}@128 vs the pre-rewrite ${ref} steps/s: ${r.engine.replace(/^ours: /, '')} ${(r.stepsPerSecond / ref).toFixed(2)}x`);
  }
  for (const size of sizes) {
    for (const solver of ['euler', 'heun', 'rk4']) {
      const ours = rows.find((r) => r.env === 'chromium' && r.engine.startsWith('ours: WGSL') && r.size === size && r.solver === solver);
      const ort = rows.find((r) => r.env === 'chromium' && r.engine.startsWith('ORT webgpu') && r.size === size && r.solver === solver);
      if (ours && ort) print(`  chromium ${solver}@${size}: WGSL engine / ORT webgpu = ${(ours.stepsPerSecond / ort.stepsPerSecond).toFixed(1)}x`);
    }
  }
}

function fmt(x) {
  return x >= 100 ? x.toFixed(0) : x >= 10 ? x.toFixed(1) : x.toFixed(2);
}
