import { expect, type Page, type Request, test } from '@playwright/test';
import { captureErrors, demoUrl, MODEL_URL, WIDGET_PAGE } from './helpers.js';

// The CPU engine's threads (src/cpu/ort-field.ts). Both test servers send COOP/COEP (vite:
// credentialless, the static one: require-corp), so their pages are cross-origin isolated
// and onnxruntime-web runs threaded. Threads must not change a single bit: the golden
// fixtures and a larger grid (where onnxruntime's kernels do split among threads) give the
// same state bytes with one thread and with two. And only onnxruntime-web's wasm-only build
// may load on the CPU path (its 14.8 MB .wasm, not the all-in-one build's 29.5 MB one).

const PAGE = '/tests/e2e/pages/cpu-engine.html';

interface Threads {
  isolated: boolean;
  count: number;
  reason: string;
}

async function openCpuPage(page: Page): Promise<void> {
  await page.goto(PAGE);
  await page.waitForFunction(() => (window as unknown as { cpuEnginePageReady?: boolean }).cpuEnginePageReady === true);
}

type Golden = { threads: Threads; cases: { title: string; error: number; bits: string }[] };
type Grid = { threads: Threads; runs: { title: string; bits: string }[] };
type CpuEnginePage = { golden(folder: string, threads?: number): Promise<Golden>; grid(url: string, w: number, h: number, steps: number, threads?: number): Promise<Grid> };

const golden = (page: Page, folder: string, threads?: number): Promise<Golden> =>
  page.evaluate(([f, t]) => (window as unknown as { cpuEnginePage: CpuEnginePage }).cpuEnginePage.golden(f, t), [folder, threads] as const);
const grid = (page: Page, threads?: number): Promise<Grid> =>
  page.evaluate(([u, t]) => (window as unknown as { cpuEnginePage: CpuEnginePage }).cpuEnginePage.grid(u, 128, 96, 12, t), [MODEL_URL, threads] as const);

/** Serves `url`'s document without the isolation headers: a host page that sends none. */
async function withoutIsolation(page: Page): Promise<void> {
  await page.route(/\.html(\?.*)?$/, async (route) => {
    const response = await route.fetch();
    const headers = { ...response.headers() };
    delete headers['cross-origin-opener-policy'];
    delete headers['cross-origin-embedder-policy'];
    await route.fulfill({ response, headers });
  });
}

function wasmRequests(page: Page): string[] {
  const urls: string[] = [];
  page.on('request', (r: Request) => {
    if (/\.wasm(\?|$)/.test(r.url())) urls.push(new URL(r.url()).pathname);
  });
  return urls;
}

test('threads give bit-identical states: golden fixtures (both Laplacian splits, within 1e-4) and a 128 x 96 grid, 1 vs 2 threads', async ({ browser }) => {
  test.setTimeout(240_000);
  const results: { golden: Golden[]; grid: Grid; workers: number }[] = [];
  for (const threads of [1, 2]) {
    const context = await browser.newContext();
    const page = await context.newPage();
    const errors = captureErrors(page);
    try {
      await openCpuPage(page);
      const sets = [await golden(page, 'golden', threads), await golden(page, 'golden-noise-nca', threads)];
      const big = await grid(page, threads);
      for (const set of sets) {
        expect(set.threads).toMatchObject({ isolated: true, count: threads });
        for (const c of set.cases) expect(c.error, c.title).toBeLessThanOrEqual(1e-4);
      }
      // onnxruntime's thread pool: threads - 1 workers beside the page's own thread.
      results.push({ golden: sets, grid: big, workers: page.workers().length });
      expect(errors).toEqual([]);
    } finally {
      await context.close();
    }
  }
  const [one, two] = results;
  if (!one || !two) throw new Error('missing run');
  expect([one.workers, two.workers]).toEqual([0, 1]);
  let compared = 0;
  for (const [s, set] of one.golden.entries()) {
    for (const [i, c] of set.cases.entries()) {
      expect(two.golden[s]?.cases[i]?.bits === c.bits, c.title).toBe(true);
      compared++;
    }
  }
  for (const [i, r] of one.grid.runs.entries()) {
    expect(two.grid.runs[i]?.bits === r.bits, `128 x 96 ${r.title}`).toBe(true);
    compared++;
  }
  expect(compared).toBeGreaterThan(30);
});

test('by default a cross-origin isolated page gets threads (up to the cores), and a page without COOP/COEP one thread, saying why', async ({ browser }) => {
  const isolated = await browser.newPage();
  await openCpuPage(isolated);
  const cores = await isolated.evaluate(() => navigator.hardwareConcurrency);
  const auto = await golden(isolated, 'golden');
  expect(auto.threads).toMatchObject({ isolated: true, count: Math.min(4, cores) });
  await isolated.close();

  const plain = await browser.newPage();
  const errors = captureErrors(plain);
  await withoutIsolation(plain);
  await openCpuPage(plain);
  const asked = await golden(plain, 'golden', 2);
  expect(asked.threads.isolated).toBe(false);
  expect(asked.threads.count).toBe(1);
  expect(asked.threads.reason).toContain('not cross-origin isolated');
  for (const c of asked.cases) expect(c.error, c.title).toBeLessThanOrEqual(1e-4);
  // A document fulfilled by the test counts as another address space, so Chromium keeps vite's
  // HMR client from reaching the dev server; those are the dev server's messages, not ours.
  expect(errors.filter((e) => !/\[vite\]|WebSocket connection/.test(e))).toEqual([]);
  await plain.close();
});

test('the built widget loads only the wasm-only onnxruntime build, once, and says how many threads it runs', async ({ page }) => {
  const errors = captureErrors(page);
  const wasm = wasmRequests(page);
  await page.goto(WIDGET_PAGE);
  expect(await page.evaluate(() => crossOriginIsolated)).toBe(true);
  await page.evaluate((src) => {
    const el = document.createElement('noise-nca');
    el.setAttribute('src', src);
    el.setAttribute('size', '64');
    el.setAttribute('backend', 'cpu');
    document.body.append(el);
  }, MODEL_URL);
  await expect(page.locator('noise-nca')).toHaveAttribute('data-backend', 'cpu', { timeout: 60_000 });
  await expect.poll(() => page.locator('noise-nca').evaluate((w) => (w as HTMLElement & { steps: number }).steps), { timeout: 30_000 }).toBeGreaterThan(2);
  const cores = await page.evaluate(() => navigator.hardwareConcurrency);
  await expect(page.locator('noise-nca')).toHaveAttribute('data-threads', String(Math.min(4, cores)));
  expect(wasm).toHaveLength(1);
  expect(wasm[0]).toMatch(/^\/dist\/widget\/ort-wasm-simd-threaded-[\w-]+\.wasm$/);
  expect(errors).toEqual([]);
});

test('the demo on the CPU engine loads only the wasm-only build and shows its thread count', async ({ page }) => {
  const errors = captureErrors(page);
  const wasm = wasmRequests(page);
  await page.goto(demoUrl({ model: 'bubbly_0101-rk4', size: 32, seed: 7, stop: 4, backend: 'cpu' }));
  await expect(page.locator('body')).toHaveAttribute('data-ready', '1', { timeout: 60_000 });
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'cpu');
  const cores = await page.evaluate(() => navigator.hardwareConcurrency);
  const count = Math.min(4, cores);
  await expect(page.locator('#engine-info')).toHaveAttribute('data-threads', String(count));
  await expect(page.locator('#engine-info')).toContainText(count === 1 ? 'one thread' : `${count} threads`);
  await expect(page.locator('body')).toHaveAttribute('data-steps', '4', { timeout: 60_000 });
  expect(wasm).toEqual(['/node_modules/onnxruntime-web/dist/ort-wasm-simd-threaded.wasm']);
  expect(errors).toEqual([]);
});
