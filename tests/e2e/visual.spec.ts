import { expect, test } from '@playwright/test';
import { MODEL_URL, openDemo, WIDGET_PAGE, waitStopped } from './helpers.js';

// Visual regression: deterministic stills (fixed model, seed and step count, then paused)
// compared with the committed baselines in tests/e2e/__screenshots__ (tolerance in
// playwright.config.ts). Update them with `scripts/test-e2e.sh --update-snapshots`.
// The test models (tests/e2e/fixtures) keep the baselines independent of the bundled models.

const SOLVERS = ['euler', 'heun', 'rk4'] as const;
const STEPS = 32;

for (const solver of SOLVERS) {
  test(`demo still, ${solver}`, async ({ page }) => {
    await openDemo(page, { model: 'bubbly_0101-rk4', backend: 'cpu', solver, dt: 1, size: 64, zoom: 2, seed: 7, stop: STEPS });
    await waitStopped(page, STEPS);
    await expect(page.locator('#panel-a')).toHaveScreenshot(`demo-${solver}.png`);
  });

  test(`widget still, ${solver}`, async ({ page }) => {
    await page.goto(WIDGET_PAGE);
    await page.evaluate(
      ([src, s, n]) => {
        const el = document.createElement('noise-nca');
        for (const [k, v] of Object.entries({ src, solver: s, dt: '1', seed: '7', size: '64', backend: 'cpu', 'max-steps': n, 'steps-per-frame': '4' })) el.setAttribute(k, v);
        el.style.width = '128px';
        document.body.append(el);
      },
      [MODEL_URL, solver, String(STEPS)] as const,
    );
    const el = page.locator('noise-nca');
    await expect.poll(() => el.evaluate((w) => (w as HTMLElement & { steps: number }).steps), { timeout: 60_000 }).toBe(STEPS);
    await expect(el).toHaveScreenshot(`widget-${solver}.png`);
  });
}

// The WebGPU engine draws the same still: compared with the CPU engine's baseline.
test('demo still on the WebGPU engine matches the CPU baseline, euler', async ({ page }) => {
  await openDemo(page, { model: 'bubbly_0101-rk4', backend: 'webgpu', solver: 'euler', dt: 1, size: 64, zoom: 2, seed: 7, stop: STEPS });
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'webgpu');
  await waitStopped(page, STEPS);
  await expect(page.locator('#panel-a')).toHaveScreenshot('demo-euler.png');
});
