import { expect, type Page, test } from '@playwright/test';
import { autocorrelation, captureErrors, demoPixels, hook, openDemo, setRange } from './helpers.js';

// The adaptive solvers in the demo (issue 12, part 3): dopri5 next to a fixed-step solver in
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
