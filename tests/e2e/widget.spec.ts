import { readFileSync } from 'node:fs';
import { expect, type Page, test } from '@playwright/test';
import { addWidgets, captureErrors, MODEL_URL, STATIC, stateAutocorrelation } from './helpers.js';

// The <noise-nca> custom element, from the built module (dist/widget/noise-nca.js).

interface WidgetInfo {
  state: string;
  steps: number;
  backend: string | undefined;
  error: string | undefined;
}

const info = (page: Page, selector: string): Promise<WidgetInfo> =>
  page.locator(selector).evaluate((el) => {
    const w = el as HTMLElement & { state: string; steps: number; engine?: { backend: string }; error?: string };
    return { state: w.state, steps: w.steps, backend: w.engine?.backend, error: w.error };
  });

test('the example page: one script tag, two widgets; the RK4-trained model grows under RK4 and diverges under Euler', async ({ page }) => {
  const errors = captureErrors(page);
  // The page, as a host would write it, has exactly one script tag.
  const html = readFileSync('examples/two-widgets.html', 'utf8');
  expect(html.match(/<script\b/g)?.length).toBe(1);
  await page.goto(`${STATIC}/examples/two-widgets.html`);
  await expect(page.locator('#left')).toHaveAttribute('state', 'running', { timeout: 60_000 });
  const left = await info(page, '#left');
  expect(left.backend).toBe('cpu'); // auto on a software adapter
  await expect(page.locator('#left')).toHaveAttribute('data-backend', 'cpu');
  // Left, as trained: a texture grows, the state's RGB channels become spatially
  // correlated (noise: ~0).
  await expect.poll(async () => (await info(page, '#left')).steps, { timeout: 90_000 }).toBeGreaterThan(40);
  const grown = await page.locator('#left').evaluate(async (el) => {
    const e = (el as HTMLElement & { engine: { readState(): Promise<Float32Array>; width: number; height: number } }).engine;
    return { state: Array.from(await e.readState()), width: e.width, height: e.height };
  });
  expect(stateAutocorrelation(grown.state, grown.width, grown.height)).toBeGreaterThan(0.3);
  // Right, the same model under forward Euler at dt 1: it leaves the divergence bound
  // (step 73 for seed 7 in PyTorch) and the widget says so.
  await expect(page.locator('#right')).toHaveAttribute('state', 'diverged', { timeout: 90_000 });
  await expect(page.locator('#right').locator('.msg')).toContainText(/diverged at step \d+ .*euler at dt 1 is unstable/);
  expect((await info(page, '#right')).steps).toBeGreaterThan(40);
  await expect(page.locator('#left')).toHaveAttribute('state', 'running');
  expect(errors).toEqual([]);
});

test('attribute validation: a console error per bad attribute and a visible error state', async ({ page }) => {
  const errors = captureErrors(page);
  await addWidgets(page, [
    { src: MODEL_URL, solver: 'rk5', size: '64' },
    { src: MODEL_URL, dt: 'fast', seed: '-1', size: '4096' },
    { solver: 'rk4' },
    { src: '/tests/e2e/fixtures/models/nope/model.json', size: '32' },
  ]);
  await expect(page.locator('#w0')).toHaveAttribute('state', 'error');
  expect((await info(page, '#w0')).error).toContain('solver="rk5" is not a solver; expected one of euler, heun, midpoint, ralston, ssprk3, rk4');
  const msg = page.locator('#w0').locator('.msg');
  await expect(msg).toBeVisible();
  await expect(msg).toContainText('rk5');
  await expect(page.locator('#w1')).toHaveAttribute('state', 'error');
  const e1 = (await info(page, '#w1')).error ?? '';
  expect(e1).toContain('dt="fast"');
  expect(e1).toContain('seed="-1"');
  expect(e1).toContain('size="4096"');
  await expect(page.locator('#w2')).toHaveAttribute('state', 'error');
  expect((await info(page, '#w2')).error).toContain('src is required');
  await expect(page.locator('#w3')).toHaveAttribute('state', 'error', { timeout: 30_000 });
  expect((await info(page, '#w3')).error).toContain('HTTP 404');
  // One console error per bad attribute (w0: solver; w1: dt, seed, size; w2: src) and one for the 404.
  expect(errors.filter((e) => e.startsWith('<noise-nca>:')).length).toBe(6);
  // Fixing the attribute recovers.
  await page.locator('#w0').evaluate((el) => el.setAttribute('solver', 'heun'));
  await expect(page.locator('#w0')).toHaveAttribute('state', 'running', { timeout: 60_000 });
});

test('attributes after start: solver, dt and seed change the running engine', async ({ page }) => {
  await addWidgets(page, [{ src: MODEL_URL, solver: 'rk4', dt: '0.5', seed: '7', size: '32', backend: 'cpu', paused: '' }]);
  await expect(page.locator('#w0')).toHaveAttribute('state', 'paused', { timeout: 60_000 });
  const read = (): Promise<{ solver: string; dt: number; steps: number }> =>
    page.locator('#w0').evaluate((el) => {
      const e = (el as HTMLElement & { engine: { solver: string; dt: number; steps: number } }).engine;
      return { solver: e.solver, dt: e.dt, steps: e.steps };
    });
  expect(await read()).toEqual({ solver: 'rk4', dt: 0.5, steps: 0 });
  await page.locator('#w0').evaluate((el) => {
    el.setAttribute('solver', 'euler');
    el.setAttribute('dt', '0.25');
  });
  expect(await read()).toMatchObject({ solver: 'euler', dt: 0.25 });
  // Removing them goes back to the defaults: the model's training solver (RK4) and dt 1.
  await page.locator('#w0').evaluate((el) => {
    el.removeAttribute('solver');
    el.removeAttribute('dt');
  });
  expect(await read()).toMatchObject({ solver: 'rk4', dt: 1 });
  await page.locator('#w0').evaluate((el) => el.removeAttribute('paused'));
  await expect.poll(async () => (await read()).steps, { timeout: 30_000 }).toBeGreaterThan(2);
  // A new seed restarts from that seed's noise: the step count goes back to 0 and the
  // state is the seed's, not the old run's.
  const seedState = (): Promise<number[]> =>
    page.locator('#w0').evaluate(async (el) => Array.from(await (el as HTMLElement & { engine: { readState(): Promise<Float32Array> } }).engine.readState()));
  await page.locator('#w0').evaluate((el) => el.setAttribute('paused', ''));
  await page.locator('#w0').evaluate((el) => el.setAttribute('seed', '8'));
  await expect.poll(async () => (await read()).steps, { timeout: 30_000 }).toBe(0);
  const eight = await seedState();
  await page.locator('#w0').evaluate((el) => el.setAttribute('seed', '7'));
  await expect.poll(async () => (await read()).steps, { timeout: 30_000 }).toBe(0);
  const seven = await seedState();
  expect(eight.some((v, i) => v !== seven[i])).toBe(true);
});

test('a diverging run shows its diverged state, fires nca-diverged and restarts on a click', async ({ page }) => {
  const errors = captureErrors(page);
  // Euler at dt 2 on the Euler-trained test model: unstable within a few dozen steps.
  await addWidgets(page, [{ src: '/tests/e2e/fixtures/models/bubbly_0101-euler/model.json', solver: 'euler', dt: '2', size: '32', backend: 'cpu', 'steps-per-frame': '4' }]);
  await page.locator('#w0').evaluate((el) => el.addEventListener('nca-diverged', () => el.setAttribute('data-diverged-event', '1')));
  await expect(page.locator('#w0')).toHaveAttribute('state', 'diverged', { timeout: 60_000 });
  await expect(page.locator('#w0')).toHaveAttribute('data-diverged-event', '1');
  const msg = page.locator('#w0').locator('.msg');
  await expect(msg).toBeVisible();
  await expect(msg).toContainText(/diverged at step \d+ .*euler at dt 2 is unstable/);
  // Stepping stops while diverged.
  const stopped = (await info(page, '#w0')).steps;
  await page.waitForTimeout(500);
  expect((await info(page, '#w0')).steps).toBe(stopped);
  // A stable dt restarts it from the seed and it runs on.
  await page.locator('#w0').evaluate((el) => el.setAttribute('dt', '0.5'));
  await expect(page.locator('#w0')).toHaveAttribute('state', 'running');
  await expect.poll(async () => (await info(page, '#w0')).steps, { timeout: 30_000 }).toBeGreaterThan(stopped + 8);
  await expect(page.locator('#w0')).toHaveAttribute('state', 'running');
  // Back to dt 2: diverged again; a click on the message restarts it.
  await page.locator('#w0').evaluate((el) => el.setAttribute('dt', '2'));
  await expect(page.locator('#w0')).toHaveAttribute('state', 'diverged', { timeout: 60_000 });
  await msg.click();
  await expect(page.locator('#w0')).toHaveAttribute('state', 'running');
  expect(errors).toEqual([]);
});

test('pauses off screen and resumes when scrolled into view', async ({ page }) => {
  await addWidgets(page, [{ src: MODEL_URL, size: '32', backend: 'cpu', style: 'margin-top: 3000px' }]);
  await expect(page.locator('#w0')).toHaveAttribute('state', 'running', { timeout: 60_000 });
  await page.waitForTimeout(800);
  expect((await info(page, '#w0')).steps).toBe(0);
  await page.locator('#w0').scrollIntoViewIfNeeded();
  await expect.poll(async () => (await info(page, '#w0')).steps, { timeout: 30_000 }).toBeGreaterThan(3);
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.waitForTimeout(300);
  const a = (await info(page, '#w0')).steps;
  await page.waitForTimeout(800);
  expect((await info(page, '#w0')).steps).toBe(a);
});

test('WebGPU widgets share one device and free their GPU buffers when removed', async ({ page }) => {
  const errors = captureErrors(page);
  await addWidgets(page, [
    { src: MODEL_URL, size: '32', backend: 'webgpu', solver: 'euler' },
    { src: '/tests/e2e/fixtures/models/dotted_0201-rk4/model.json', size: '32', backend: 'webgpu', solver: 'euler' },
  ]);
  for (const id of ['#w0', '#w1']) {
    await expect(page.locator(id)).toHaveAttribute('state', 'running', { timeout: 60_000 });
    await expect(page.locator(id)).toHaveAttribute('data-backend', 'webgpu');
  }
  const r = await page.evaluate(async () => {
    type E = { device: GPUDevice; liveBuffers: number; destroyed: boolean };
    const [a, b] = [...document.querySelectorAll('noise-nca')].map((el) => (el as unknown as { engine: E }).engine);
    if (!a || !b) throw new Error('two engines expected');
    const same = a.device === b.device;
    const live = a.liveBuffers;
    document.querySelector('#w0')?.remove();
    await new Promise((res) => setTimeout(res, 100));
    return { same, live, afterLive: a.liveBuffers, destroyed: a.destroyed, otherAlive: !b.destroyed };
  });
  expect(r.same).toBe(true);
  expect(r.live).toBeGreaterThan(0);
  expect(r.afterLive).toBe(0);
  expect(r.destroyed).toBe(true);
  expect(r.otherAlive).toBe(true);
  await expect.poll(async () => (await info(page, '#w1')).steps, { timeout: 30_000 }).toBeGreaterThan(2);
  expect(errors).toEqual([]);
});

test('blend-src and blend-amount: at amount 1 the element grows the partner alone; the amount changes in place, a removed blend-src rebuilds without it, a bad amount is an error', async ({
  page,
}) => {
  const errors = captureErrors(page);
  const partner = MODEL_URL.replace('bubbly_0101-rk4', 'dotted_0201-rk4');
  const common = { seed: '4', size: '32', backend: 'cpu', solver: 'heun', 'max-steps': '5' };
  await addWidgets(page, [
    { ...common, src: MODEL_URL, 'blend-src': partner, 'blend-amount': '1' },
    { ...common, src: partner },
  ]);
  const state = (id: string): Promise<number[]> =>
    page.locator(id).evaluate(async (el) => Array.from(await (el as HTMLElement & { engine: { readState(): Promise<Float32Array> } }).engine.readState()));
  const blend = (id: string): Promise<{ model: string; amount: number } | null> =>
    page.locator(id).evaluate((el) => {
      const b = (el as HTMLElement & { engine: { blend: { model: { name: string }; amount: number } | null } }).engine.blend;
      return b && { model: b.model.name, amount: b.amount };
    });
  for (const id of ['#w0', '#w1']) await expect.poll(() => info(page, id).then((i) => i.steps), { timeout: 60_000 }).toBe(5);
  expect(await blend('#w0')).toEqual({ model: 'dotted_0201-rk4', amount: 1 });
  expect(await state('#w0')).toEqual(await state('#w1'));
  // The same engine takes the new amount (the element keeps it: no rebuild).
  await page.locator('#w0').evaluate((el) => {
    (el as HTMLElement & { engineBefore?: unknown }).engineBefore = (el as HTMLElement & { engine: unknown }).engine;
    el.setAttribute('blend-amount', '0.3');
  });
  expect(await blend('#w0')).toEqual({ model: 'dotted_0201-rk4', amount: 0.3 });
  expect(
    await page.locator('#w0').evaluate((el) => (el as HTMLElement & { engineBefore?: unknown; engine: unknown }).engineBefore === (el as HTMLElement & { engine: unknown }).engine),
  ).toBe(true);
  await page.locator('#w0').evaluate((el) => el.removeAttribute('blend-src'));
  await expect.poll(() => blend('#w0'), { timeout: 30_000 }).toBeNull();
  await page.locator('#w0').evaluate((el) => el.setAttribute('blend-amount', '2'));
  await expect(page.locator('#w0')).toHaveAttribute('state', 'error');
  expect((await info(page, '#w0')).error).toContain('blend-amount="2" must be a number in [0, 1]');
  expect(errors).toEqual(['<noise-nca>: blend-amount="2" must be a number in [0, 1]']);
});
