// Opens the benchmark pages in headless Chromium (Debian's /usr/bin/chromium) and runs the
// browser benchmark there: browser.html (onnxruntime-web's backends, our WGSL engine) and
// one cpu-page.html per CPU engine configuration, which `interleave` (bench/measure.ts)
// times in turn. The dev server makes the pages cross-origin isolated (vite.config.ts), so
// the two-thread configuration gets its threads. Flags: scripts/chromium-flags.mjs.
import { relative } from 'node:path';
import { chromium } from 'playwright-core';
import { CHROMIUM_PATH, COMMON_FLAGS } from '../scripts/chromium-flags.mjs';

const ARGS = [...COMMON_FLAGS, '--enable-unsafe-webgpu'];

/**
 * @param {object} o
 * @param {string} o.origin the dev server
 * @param {string} o.modelDir @param {string} o.root
 * @param {(row: object) => void} o.report @param {(line: string) => void} o.log
 * @param {number[]} o.sizes @param {number} o.rounds @param {boolean} o.cpuOnly
 * @param {{ interleave: Function, sliceMsFor: Function }} o.measure bench/measure.ts
 * @param {{ CPU_CONFIGS: string[], CPU_CONFIG_ROWS: Record<string, string> }} o.configs bench/cpu-configs.ts
 */
export async function runBrowserBench(o) {
  const rel = relative(o.root, o.modelDir);
  if (rel.startsWith('..')) throw new Error(`the bench model must be inside the repository for the dev server: ${o.modelDir}`);
  const modelUrl = `/${rel}/model.json`;
  const browser = await chromium.launch({ executablePath: CHROMIUM_PATH, headless: true, args: ARGS });
  const open = async (path) => {
    const page = await browser.newPage();
    page.on('console', (msg) => {
      const text = msg.text();
      if (text.startsWith('row ')) o.report(JSON.parse(text.slice(4)));
      else if (msg.type() === 'error' || msg.type() === 'warning') o.log(`  [page ${path}] ${text}`);
    });
    page.on('pageerror', (e) => o.log(`  [page error ${path}] ${e.message}`));
    await page.goto(`${o.origin}${path}`);
    return page;
  };
  try {
    o.log(`chromium: ${await browser.version()}`);
    let adapter = 'not used (--cpu-only)';
    if (!o.cpuOnly) {
      const page = await open('/bench/browser.html');
      await page.waitForFunction(() => window.benchReady === true, null, { timeout: 120_000 });
      const result = await page.evaluate(([url, s]) => window.runBench(url, s), [modelUrl, o.sizes]);
      adapter = result.adapter;
      await page.close();
    }
    const runners = [];
    for (const config of o.configs.CPU_CONFIGS) {
      const page = await open(`/bench/cpu-page.html?config=${config}`);
      await page.waitForFunction(() => window.cpuPageReady === true, null, { timeout: 120_000 });
      const { isolated } = await page.evaluate((url) => window.cpuPage.init(url), modelUrl);
      let said = false;
      runners.push({
        env: 'chromium',
        engine: o.configs.CPU_CONFIG_ROWS[config],
        async prepare(size, solver) {
          await page.bringToFront();
          const r = await page.evaluate(([s, v]) => window.cpuPage.prepare(s, v), [size, solver]);
          if (!said) o.log(`  chromium ${config}: cross-origin isolated ${isolated}, threads ${r.threads}`);
          said = true;
          return r.msPerStep;
        },
        // The page in front: Chromium may run a background page's renderer at a lower priority.
        async slice(ms, chunk) {
          await page.bringToFront();
          return page.evaluate(([m, c]) => window.cpuPage.slice(m, c), [ms, chunk]);
        },
        dispose: () => page.evaluate(() => window.cpuPage.dispose()),
      });
    }
    await o.measure.interleave(runners, { sizes: o.sizes, rounds: o.rounds, sliceMs: o.measure.sliceMsFor, log: o.log }, o.report);
    return { adapter };
  } finally {
    await browser.close();
  }
}
