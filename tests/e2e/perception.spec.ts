import { expect, type Page, test } from '@playwright/test';
import { addWidgets, captureErrors, demoPixels, hook, MODEL_URL, meanAbsDiff, openDemo, setRange, stateAutocorrelation } from './helpers.js';

// The perception's rotation and alignment (docs/method.md section 1, "Rotation and alignment
// of the perception") in the demo's controls and URL and in the widget's attributes. The
// engines' own arithmetic is checked by the unit tests; here: that the page and the element
// hand the angle to every engine they build, and keep it.

const CPU32 = { model: 'bubbly_0101-rk4', backend: 'cpu', size: 32, seed: 7, paused: 1 } as const;
const STEPS = 8;

type Angles = (number | number[])[];
const angles = (page: Page): Promise<Angles> => hook(page, (h) => (h as unknown as { angles(): Angles }).angles());
const run = (page: Page, n: number): Promise<void> => hook(page, (h, k) => h.run(k), n);
const readState = (page: Page, i = 0): Promise<number[]> => hook(page, (h, k) => h.readState(k), i);
const idle = (page: Page): Promise<void> => hook(page, (h) => h.idle());

function maxAbsDiff(a: readonly number[], b: readonly number[]): number {
  let m = 0;
  for (let i = 0; i < a.length; i++) m = Math.max(m, Math.abs((a[i] ?? 0) - (b[i] ?? 0)));
  return m;
}

test('demo: rotation and alignment from the controls turn the texture, go into the URL and come back on reload', async ({ page }) => {
  const errors = captureErrors(page);
  await openDemo(page, CPU32);
  await expect(page.locator('#alignment option')).toHaveText(['cartesian', 'polar', 'bipolar']);
  expect(await angles(page)).toEqual([0]);
  await run(page, STEPS);
  const plain = await demoPixels(page);

  await page.locator('#alignment').selectOption('polar');
  await setRange(page, '#rotation', 45);
  await expect(page.locator('#rotation-value')).toHaveText('45°');
  const url = new URL(page.url());
  expect(url.searchParams.get('alignment')).toBe('polar');
  expect(url.searchParams.get('rotation')).toBe('45');
  // Polar depends on the cell: a 32 x 32 map, not one number.
  const [map] = await angles(page);
  expect(Array.isArray(map) && map.length).toBe(32 * 32);
  await page.locator('#reset').click();
  await run(page, STEPS);
  const turned = await demoPixels(page);
  // Same model, seed and steps; only the perception's frame differs.
  expect(meanAbsDiff(plain, turned)).toBeGreaterThan(1);

  await page.reload();
  await expect(page.locator('body')).toHaveAttribute('data-ready', '1', { timeout: 60_000 });
  await expect(page.locator('#alignment')).toHaveValue('polar');
  await expect(page.locator('#rotation')).toHaveValue('45');
  await expect(page.locator('#rotation-value')).toHaveText('45°');
  expect(await angles(page)).toEqual([map]);
  await run(page, STEPS);
  // The reloaded page grows exactly what the controls grew.
  expect(meanAbsDiff(turned, await demoPixels(page))).toBe(0);

  // Kept by a model change and by the comparison's second panel.
  await page.locator('.model[data-id="bubbly_0101-euler"]').click();
  await idle(page);
  await page.locator('#compare').check();
  await idle(page);
  expect(await angles(page)).toEqual([map, map]);
  // Back to the plain perception: out of the URL, and the engines take 0 again.
  await page.locator('#alignment').selectOption('cartesian');
  await setRange(page, '#rotation', 0);
  expect(await angles(page)).toEqual([0, 0]);
  expect(new URL(page.url()).searchParams.has('alignment')).toBe(false);
  expect(new URL(page.url()).searchParams.has('rotation')).toBe(false);
  await expect(page.locator('#url-notice')).toBeHidden();
  expect(errors).toEqual([]);
});

test('demo: a rotation changed while running applies at once', async ({ page }) => {
  await openDemo(page, CPU32);
  await run(page, 4);
  await setRange(page, '#rotation', -90);
  await run(page, 4);
  const changed = await readState(page);
  await setRange(page, '#rotation', 0);
  await page.locator('#reset').click();
  await run(page, 8);
  expect(maxAbsDiff(changed, await readState(page))).toBeGreaterThan(1e-3);
  expect(await angles(page)).toEqual([0]);
});

test('demo: bad rotation and alignment in the URL fall back to the defaults with a notice', async ({ page }) => {
  const errors = captureErrors(page);
  await openDemo(page, { ...CPU32, alignment: 'spiral', rotation: 'abc' });
  const notice = page.locator('#url-notice');
  await expect(notice).toBeVisible();
  await expect(notice).toContainText('rotation="abc" must be a number of degrees in [-180, 180]');
  await expect(notice).toContainText('alignment="spiral" must be one of cartesian, polar, bipolar');
  await expect(notice).toHaveAttribute('data-ignored', 'rotation alignment');
  await expect(page.locator('#alignment')).toHaveValue('cartesian');
  await expect(page.locator('#rotation')).toHaveValue('0');
  expect(await hook(page, (h) => h.state())).toMatchObject({ rotation: 0, alignment: 'cartesian' });
  expect(await angles(page)).toEqual([0]);
  // The URL is written again without them; the page runs as usual.
  const url = new URL(page.url());
  expect(url.searchParams.has('alignment')).toBe(false);
  expect(url.searchParams.has('rotation')).toBe(false);
  await run(page, 2);
  expect((await hook(page, (h) => h.steps()))[0]).toBe(2);
  expect(errors).toEqual([]);
});

test('demo: a device loss on WebGPU keeps the angle: the recovered engine grows what the CPU engine grows', async ({ page }) => {
  const errors = captureErrors(page);
  await openDemo(page, { ...CPU32, backend: 'webgpu', solver: 'euler', alignment: 'bipolar', rotation: 30 });
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'webgpu');
  const before = await angles(page);
  expect(before.map((a) => Array.isArray(a) && a.length)).toEqual([32 * 32]);
  await run(page, 2);
  expect(await hook(page, (h) => (h as unknown as { loseDevice(): number }).loseDevice())).toBe(1);
  await expect(page.locator('body')).toHaveAttribute('data-recovery', 'recovered', { timeout: 30_000 });
  expect(await angles(page)).toEqual(before);
  await page.locator('#reset').click();
  await run(page, STEPS);
  const gpu = await readState(page);
  await page.locator('#backend').selectOption('cpu');
  await idle(page);
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'cpu');
  await run(page, STEPS);
  expect(maxAbsDiff(gpu, await readState(page))).toBeLessThan(1e-3);
  // A console warning for the loss is expected; no errors.
  expect(errors).toEqual([]);
});

interface Grown {
  state: string;
  steps: number;
  /** undefined while the element has no engine yet. */
  angle: number | number[] | undefined;
  values: number[];
}

const grown = (page: Page, id: string): Promise<Grown> =>
  page.locator(id).evaluate(async (el) => {
    const w = el as HTMLElement & { state: string; steps: number; engine?: { angle: number | Float32Array; readState(): Promise<Float32Array> } };
    const e = w.engine;
    if (!e) return { state: w.state, steps: 0, angle: undefined, values: [] };
    const a = e.angle;
    return { state: w.state, steps: w.steps, angle: typeof a === 'number' ? a : Array.from(a), values: Array.from(await e.readState()) };
  });

test('widget: alignment="bipolar" rotation="90" grows a texture that differs from the plain one of the same seed', async ({ page }) => {
  const errors = captureErrors(page);
  const common = { src: MODEL_URL, seed: '7', size: '32', backend: 'cpu', 'max-steps': '32', 'steps-per-frame': '4' };
  await addWidgets(page, [{ ...common, alignment: 'bipolar', rotation: '90' }, common]);
  for (const id of ['#w0', '#w1']) await expect.poll(async () => (await grown(page, id)).steps, { timeout: 60_000 }).toBe(32);
  const turned = await grown(page, '#w0');
  const plain = await grown(page, '#w1');
  expect(turned.state).toBe('running');
  expect(Array.isArray(turned.angle) && turned.angle.length).toBe(32 * 32);
  expect(plain.angle).toBe(0);
  // Not diverged (finite, inside the divergence bound), not noise, and not the plain texture.
  expect(turned.values.every((v) => Number.isFinite(v) && Math.abs(v) < 10)).toBe(true);
  expect(stateAutocorrelation(turned.values, 32, 32)).toBeGreaterThan(0.3);
  expect(maxAbsDiff(turned.values, plain.values)).toBeGreaterThan(0.05);
  // Changed in place, and removed back to the plain perception.
  await page.locator('#w1').evaluate((el) => el.setAttribute('rotation', '45'));
  await expect.poll(async () => (await grown(page, '#w1')).angle).toBeCloseTo(Math.PI / 4, 6);
  await page.locator('#w0').evaluate((el) => {
    el.removeAttribute('alignment');
    el.removeAttribute('rotation');
  });
  await expect.poll(async () => (await grown(page, '#w0')).angle).toBe(0);
  expect(errors).toEqual([]);
});

test('widget: a bad alignment or rotation is one specific error', async ({ page }) => {
  const errors = captureErrors(page);
  await addWidgets(
    page,
    [
      { src: MODEL_URL, size: '32', backend: 'cpu', alignment: 'spiral' },
      { src: MODEL_URL, size: '32', backend: 'cpu', rotation: 'abc' },
    ],
    true,
  );
  await expect(page.locator('#w0')).toHaveAttribute('state', 'error');
  await expect(page.locator('#w1')).toHaveAttribute('state', 'error');
  await expect(page.locator('#w0').locator('.msg')).toContainText('alignment="spiral" must be one of cartesian, polar, bipolar');
  await expect(page.locator('#w1').locator('.msg')).toContainText('rotation="abc" must be a number of degrees in [-360000, 360000]');
  const events = (id: string): Promise<string[]> => page.locator(id).evaluate((el) => (el as unknown as { events: string[] }).events);
  expect(await events('#w0')).toEqual(['nca-error']);
  expect(await events('#w1')).toEqual(['nca-error']);
  expect(errors.filter((e) => e.startsWith('<noise-nca>:'))).toEqual([
    '<noise-nca>: alignment="spiral" must be one of cartesian, polar, bipolar',
    '<noise-nca>: rotation="abc" must be a number of degrees in [-360000, 360000]',
  ]);
  // Fixed, it runs.
  await page.locator('#w0').evaluate((el) => el.setAttribute('alignment', 'polar'));
  await expect(page.locator('#w0')).toHaveAttribute('state', 'running', { timeout: 60_000 });
});
