// Opens bench/browser.html in headless Chromium (Debian's /usr/bin/chromium) and runs
// the browser benchmark there. Flags: scripts/chromium-flags.mjs.
import { relative } from 'node:path';
import { chromium } from 'playwright-core';
import { CHROMIUM_PATH, COMMON_FLAGS } from '../scripts/chromium-flags.mjs';

const ARGS = [...COMMON_FLAGS, '--enable-unsafe-webgpu'];

export async function runBrowserBench(origin, modelDir, root, report, sizes) {
  const rel = relative(root, modelDir);
  if (rel.startsWith('..')) throw new Error(`the bench model must be inside the repository for the dev server: ${modelDir}`);
  const browser = await chromium.launch({ executablePath: CHROMIUM_PATH, headless: true, args: ARGS });
  try {
    const page = await browser.newPage();
    page.on('console', (msg) => {
      const text = msg.text();
      if (text.startsWith('row ')) report(JSON.parse(text.slice(4)));
      else if (msg.type() === 'error') process.stderr.write(`  [page] ${text}\n`);
    });
    page.on('pageerror', (e) => process.stderr.write(`  [page error] ${e.message}\n`));
    await page.goto(`${origin}/bench/browser.html`);
    await page.waitForFunction(() => window.benchReady === true, null, { timeout: 120_000 });
    process.stderr.write(`chromium: ${await browser.version()}\n`);
    const result = await page.evaluate(([url, s]) => window.runBench(url, s), [`/${rel}/model.json`, sizes]);
    return { adapter: result.adapter };
  } finally {
    await browser.close();
  }
}
