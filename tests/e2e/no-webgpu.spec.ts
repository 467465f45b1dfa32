import { expect, test } from '@playwright/test';
import { autocorrelation, captureErrors, demoPixels, MODEL_URL, openDemo, WIDGET_PAGE, waitStopped } from './helpers.js';

// Run by the 'no-webgpu' project: Chromium launched without --enable-unsafe-webgpu, and
// navigator.gpu removed as well, so both ways WebGPU can be missing are covered.

test('CPU fallback without WebGPU: the demo runs and says so', async ({ page }) => {
  const errors = captureErrors(page);
  await openDemo(page, { model: 'bubbly_0101-rk4', size: 64, seed: 7, stop: 40 });
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'cpu');
  await expect(page.locator('#status')).toContainText('Running on the CPU');
  await expect(page.locator('#status')).toContainText(/no WebGPU|no adapter/);
  await waitStopped(page, 40);
  expect(autocorrelation(await demoPixels(page))).toBeGreaterThan(0.3);
  expect(errors).toEqual([]);
});

test('CPU fallback with navigator.gpu removed: demo and widget', async ({ page }) => {
  await page.addInitScript(() => {
    Object.defineProperty(Navigator.prototype, 'gpu', { get: () => undefined, configurable: true });
  });
  const errors = captureErrors(page);
  await openDemo(page, { model: 'bubbly_0101-rk4', size: 32, seed: 7, stop: 4 });
  await expect(page.locator('#engine-info')).toContainText('navigator.gpu is missing');
  await waitStopped(page, 4);
  await page.goto(WIDGET_PAGE);
  await page.evaluate((src) => {
    const el = document.createElement('noise-nca');
    el.setAttribute('src', src);
    el.setAttribute('size', '32');
    document.body.append(el);
  }, MODEL_URL);
  await expect(page.locator('noise-nca')).toHaveAttribute('data-backend', 'cpu', { timeout: 60_000 });
  await expect.poll(() => page.locator('noise-nca').evaluate((w) => (w as HTMLElement & { steps: number }).steps), { timeout: 30_000 }).toBeGreaterThan(2);
  expect(errors).toEqual([]);
});
