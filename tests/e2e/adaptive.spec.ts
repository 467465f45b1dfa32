import { expect, type Page, test } from '@playwright/test';
import { autocorrelation, captureErrors, demoPixels, hook, MODEL_URL, openDemo, setRange, WIDGET_PAGE } from './helpers.js';

// The adaptive solvers in the demo: dopri5 next to a fixed-step solver in
// the comparison view, its tolerance control and its live readout of the accepted dt and the
// rejected steps.

const run = (page: Page, n: number): Promise<void> => hook(page, (h, k) => h.run(k), n);
const steps = (page: Page): Promise<number[]> => hook(page, (h) => h.steps());
const readoutDt = async (page: Page): Promise<number> => Number(await page.locator('#adaptive-b').getAttribute('data-dt'));

test('comparison: euler next to dopri5; the dt readout changes, the adaptive panel grows', async ({ page }) => {
  const errors = captureErrors(page);
  await openDemo(page, { model: 'bubbly_0101-rk4', backend: 'cpu', size: 32, seed: 7, paused: 1, solver: 'euler' });
  await expect(page.locator('#rtol-row')).toBeHidden();
  await page.locator('#compare').check();
  await expect(page.locator('#panel-b canvas')).toHaveCount(1);
  await page.locator('#solver2').selectOption('dopri5');
  await expect(page.locator('#rtol-row')).toBeVisible();
  await expect(page.locator('#label-b')).toHaveText('dopri5 · rtol 0.001');
  await expect(page.locator('#label-a')).toHaveText('euler · dt 1');
  const seedPixels = await demoPixels(page);
  const half = 32 + 4;
  expect(Math.abs(autocorrelation(seedPixels, half, 32))).toBeLessThan(0.1);

  await run(page, 1);
  await expect(page.locator('#adaptive-b')).toBeVisible();
  await expect(page.locator('#adaptive-a')).toBeHidden();
  const first = await readoutDt(page);
  expect(first).toBeGreaterThan(0);
  await run(page, 3);
  const later = await readoutDt(page);
  // The controller grows the step from its cautious start (about 0.08 to 0.5 on this model).
  expect(later).not.toBe(first);
  expect(later).toBeGreaterThan(first);
  await expect(page.locator('#adaptive-b')).toContainText(/dt [\d.]+ \(median [\d.]+\) · \d+ rejected · t [\d.]+/);
  // step(n) means n accepted steps: both panels count the same.
  expect(await steps(page)).toEqual([4, 4]);
  await run(page, 40);
  const grown = await demoPixels(page);
  expect(autocorrelation(grown, half, 32)).toBeGreaterThan(0.3);

  // The tolerance slider: rtol in the URL, the readout restarts with the reset.
  await setRange(page, '#rtol', -4);
  await expect(page.locator('#rtol-value')).toHaveText('0.0001');
  expect(page.url()).toMatch(/rtol=0\.0001/);
  expect(page.url()).toMatch(/solver2=dopri5/);
  await page.locator('#reset').click();
  await run(page, 2);
  expect(Number(await page.locator('#adaptive-b').getAttribute('data-rejected'))).toBeGreaterThanOrEqual(0);
  expect(await readoutDt(page)).toBeGreaterThan(0);
  expect(errors).toEqual([]);
});

test('a URL with solver=bs3 and rtol opens the adaptive solver with that tolerance (WebGPU engine)', async ({ page }) => {
  const errors = captureErrors(page);
  await openDemo(page, { model: 'bubbly_0101-rk4', backend: 'webgpu', size: 32, seed: 7, paused: 1, solver: 'bs3', rtol: 0.01 });
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'webgpu');
  await expect(page.locator('#solver')).toHaveValue('bs3');
  await expect(page.locator('#rtol-row')).toBeVisible();
  await expect(page.locator('#rtol-value')).toHaveText('0.01');
  await expect(page.locator('#label-a')).toHaveText('bs3 · rtol 0.01');
  await run(page, 3);
  await expect(page.locator('#adaptive-a')).toBeVisible();
  expect(Number(await page.locator('#adaptive-a').getAttribute('data-dt'))).toBeGreaterThan(0);
  expect(errors).toEqual([]);
});

test('<noise-nca solver="dopri5" rtol="...">: the adaptive solver runs, rtol changes keep the engine, a bad rtol is one error', async ({ page }) => {
  const errors = captureErrors(page);
  await page.goto(WIDGET_PAGE);
  await page.waitForFunction(() => customElements.get('noise-nca') !== undefined);
  await page.evaluate((src) => {
    for (const [id, attrs] of [
      ['w0', { src, solver: 'dopri5', rtol: '1e-4', size: '32', backend: 'cpu', seed: '7' }],
      ['w1', { src, solver: 'bs3', rtol: 'loose', size: '32' }],
    ] as const) {
      const el = document.createElement('noise-nca');
      el.id = id;
      for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, v);
      document.body.append(el);
    }
  }, MODEL_URL);
  await expect(page.locator('#w0')).toHaveAttribute('state', 'running', { timeout: 60_000 });
  const read = (): Promise<{ solver: string; rtol: number; accepted: number }> =>
    page.locator('#w0').evaluate((el) => {
      const e = (el as HTMLElement & { engine: { solver: string; tolerance: { rtol: number }; adaptive: { accepted: number } | null } }).engine;
      return { solver: e.solver, rtol: e.tolerance.rtol, accepted: e.adaptive?.accepted ?? -1 };
    });
  await expect.poll(async () => (await read()).accepted, { timeout: 30_000 }).toBeGreaterThan(2);
  expect(await read()).toMatchObject({ solver: 'dopri5', rtol: 1e-4 });
  const engineBefore = await page.locator('#w0').evaluate((el) => {
    (window as unknown as { firstEngine: unknown }).firstEngine = (el as HTMLElement & { engine: unknown }).engine;
  });
  expect(engineBefore).toBeUndefined();
  await page.locator('#w0').evaluate((el) => el.setAttribute('rtol', '0.01'));
  await expect.poll(async () => (await read()).rtol).toBe(0.01);
  expect(await page.locator('#w0').evaluate((el) => (el as HTMLElement & { engine: unknown }).engine === (window as unknown as { firstEngine: unknown }).firstEngine)).toBe(true);
  await expect(page.locator('#w1')).toHaveAttribute('state', 'error');
  expect(errors.filter((e) => e.startsWith('<noise-nca>:'))).toEqual([expect.stringContaining('rtol="loose" must be a number in [1e-8, 0.5]')]);
});
