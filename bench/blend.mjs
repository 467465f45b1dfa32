// `node bench/blend.mjs [--sizes=64,128] [--rounds=5]`: what blending two models costs, steps/s of
// the CPU engine and the WGSL engine (Dawn) with the model alone, blended at amount 0 and at 0.5,
// on tests/fixtures/golden-blend/'s pair (hidden 96 and 48), Heun. Prints a table; a script, not a test.
import { existsSync } from 'node:fs';
import { cpus, loadavg } from 'node:os';
import { resolve } from 'node:path';
import { createServer } from 'vite';

const root = resolve(import.meta.dirname, '..');
const option = (name, fallback) => process.argv.find((x) => x.startsWith(`--${name}=`))?.slice(name.length + 3) ?? fallback;
const sizes = option('sizes', '64,128').split(',').map(Number);
const rounds = Number(option('rounds', '5'));
const ICDS = ['/usr/share/vulkan/icd.d/lvp_icd.x86_64.json', '/usr/lib/chromium/vk_swiftshader_icd.json'];
if (!process.env.VK_ICD_FILENAMES) {
  const icd = ICDS.find((p) => existsSync(p));
  if (icd) process.env.VK_ICD_FILENAMES = icd;
}
const load = () =>
  `load average ${loadavg()
    .map((x) => x.toFixed(2))
    .join(' ')} on ${cpus().length} cores`;
const before = load();
const server = await createServer({ root, configFile: resolve(root, 'vite.config.ts'), logLevel: 'error', server: { middlewareMode: true, hmr: false } });
try {
  const { runBlendBench } = await server.ssrLoadModule('/bench/blend-bench.ts');
  const { rows } = await runBlendBench(resolve(root, 'tests/fixtures'), sizes, rounds, (l) => process.stderr.write(`${l}\n`));
  const fmt = (v) => v.toFixed(v >= 100 ? 0 : 1);
  console.log('Blending two models: steps/s, Heun (median of interleaved rounds; higher is better)');
  console.log('| engine | grid | alone | blend, amount 0 | blend, amount 0.5 | 0.5 vs alone |');
  console.log('|---|---:|---:|---:|---:|---:|');
  for (const r of rows) console.log(`| ${r.engine} | ${r.size} | ${fmt(r.alone)} | ${fmt(r.zero)} | ${fmt(r.half)} | ${(r.half / r.alone).toFixed(2)}x |`);
  console.log(`  ${before} at the start, ${load()} at the end`);
} finally {
  await server.close();
}
