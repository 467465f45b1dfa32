import { expect, type Page, test } from '@playwright/test';
import { addWidgets, autocorrelation, demoPixels, hook, MODEL_URL, meanAbsDiff, openDemo } from './helpers.js';

// A lost GPU device (GPUDevice.destroy() on the engines' shared device, what a driver reset
// or a GPU process crash does to a page): the demo and the widget say so once, recover by
// themselves on a fresh device (or the CPU engine) and run on, with no console-error storm
// and nothing thrown into the host page.

/** Console errors, console warnings, uncaught page errors and unhandled rejections, from now on. */
interface Trouble {
  errors: string[];
  warnings: string[];
}

async function watch(page: Page): Promise<Trouble> {
  const t: Trouble = { errors: [], warnings: [] };
  page.on('console', (m) => {
    if (m.type() === 'error') t.errors.push(m.text());
    if (m.type() === 'warning') t.warnings.push(m.text());
  });
  page.on('pageerror', (e) => t.errors.push(`pageerror: ${e.message}`));
  await page.addInitScript(() => {
    const w = window as unknown as { rejections: string[] };
    w.rejections = [];
    window.addEventListener('unhandledrejection', (e) => w.rejections.push(String(e.reason)));
  });
  return t;
}

const rejections = (page: Page): Promise<string[]> => page.evaluate(() => (window as unknown as { rejections: string[] }).rejections);

interface Recovery {
  count: number;
  lost: boolean;
  checkpointSteps: (number | undefined)[];
}
type Hooked = { recovery(): Recovery; loseDevice(): number };
const recovery = (page: Page): Promise<Recovery> => hook(page, (h) => (h as unknown as Hooked).recovery());
const loseDevice = (page: Page): Promise<number> => hook(page, (h) => (h as unknown as Hooked).loseDevice());
const steps = (page: Page): Promise<number[]> => hook(page, (h) => h.steps());

/** Every text the status line shows from now on. */
async function recordStatus(page: Page): Promise<void> {
  await page.evaluate(() => {
    const el = document.getElementById('status');
    const w = window as unknown as { statuses: string[] };
    w.statuses = [];
    if (el) new MutationObserver(() => w.statuses.push(el.textContent ?? '')).observe(el, { childList: true, characterData: true, subtree: true });
  });
}
const statuses = (page: Page): Promise<string[]> => page.evaluate(() => (window as unknown as { statuses: string[] }).statuses);

/** Opens the demo on WebGPU with two panels and waits for a checkpoint of a grown state. */
async function openGrown(page: Page): Promise<void> {
  await openDemo(page, { model: 'bubbly_0101-euler', backend: 'webgpu', solver: 'euler', size: 32, seed: 3, compare: 1, solver2: 'heun', spf: 2 });
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'webgpu');
  await expect.poll(async () => (await recovery(page)).checkpointSteps[1] ?? 0, { timeout: 60_000 }).toBeGreaterThan(10);
}

test('demo: a lost device is said once, the page recovers on a new WebGPU device from its checkpoint and keeps growing', async ({ page }) => {
  const t = await watch(page);
  await openGrown(page);
  await recordStatus(page);
  const checkpoint = (await recovery(page)).checkpointSteps[0] ?? 0;
  const errorsBefore = t.errors.length;
  expect(await loseDevice(page)).toBe(1); // both panels share one device
  await expect(page.locator('body')).toHaveAttribute('data-recovery', 'recovered', { timeout: 30_000 });
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'webgpu');
  await expect(page.locator('#engine-info')).toContainText('WebGPU engine on a new device');
  await expect(page.locator('#status')).toContainText('Recovered from a GPU device loss from the state at step');
  // Restored, not restarted: the step count goes on from the checkpoint.
  expect((await steps(page))[0]).toBeGreaterThanOrEqual(checkpoint);
  // It keeps growing: more steps, a changing canvas, a texture with structure.
  const a = await demoPixels(page);
  const s0 = (await steps(page))[0] ?? 0;
  await expect.poll(async () => (await steps(page))[0] ?? 0, { timeout: 30_000 }).toBeGreaterThan(s0 + 8);
  const b = await demoPixels(page);
  expect(meanAbsDiff(a, b)).toBeGreaterThan(0.5);
  expect(autocorrelation(b, 0, 32)).toBeGreaterThan(0.3);
  // Three seconds after the loss: told once (one status line, one warning), no console errors.
  await page.waitForTimeout(3000);
  const lostLines = (await statuses(page)).filter((s) => s.includes('GPU device was lost'));
  expect(lostLines).toHaveLength(1);
  expect(t.warnings.filter((w) => w.includes('GPU device was lost'))).toHaveLength(1);
  const after = t.errors.slice(errorsBefore);
  console.log(`console errors after the device loss: ${after.length}`);
  expect(after).toEqual([]);
  expect(await rejections(page)).toEqual([]);
  expect((await recovery(page)).count).toBe(1);
});

test('demo: a device lost again and again is recovered on WebGPU three times, then on the CPU engine', async ({ page }) => {
  const t = await watch(page);
  await openGrown(page);
  for (let i = 1; i <= 4; i++) {
    expect(await loseDevice(page)).toBe(1);
    await expect.poll(async () => (await recovery(page)).count, { timeout: 30_000 }).toBe(i);
    await expect(page.locator('body')).toHaveAttribute('data-recovery', i <= 3 ? 'recovered' : 'cpu');
  }
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'cpu');
  await expect(page.locator('#engine-info')).toContainText('the GPU device was lost and no new one could be had');
  expect(await loseDevice(page)).toBe(0); // nothing left on the GPU
  const s0 = (await steps(page))[0] ?? 0;
  await expect.poll(async () => (await steps(page))[0] ?? 0, { timeout: 30_000 }).toBeGreaterThan(s0 + 8);
  expect(t.errors).toEqual([]);
  expect(t.warnings.filter((w) => w.includes('GPU device was lost'))).toHaveLength(4);
  expect(await rejections(page)).toEqual([]);
});

test('demo: when no new adapter can be had the page falls back to the CPU engine and runs on', async ({ page }) => {
  const t = await watch(page);
  await openGrown(page);
  // The browser refuses WebGPU from now on (what a blocklisted or crashed GPU looks like).
  await page.evaluate(() => {
    Object.defineProperty(navigator.gpu, 'requestAdapter', { value: () => Promise.resolve(null) });
  });
  await loseDevice(page);
  await expect(page.locator('body')).toHaveAttribute('data-recovery', 'cpu', { timeout: 30_000 });
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'cpu');
  await expect(page.locator('#status')).toContainText('requestAdapter returned no adapter');
  const a = await demoPixels(page);
  const s0 = (await steps(page))[0] ?? 0;
  await expect.poll(async () => (await steps(page))[0] ?? 0, { timeout: 30_000 }).toBeGreaterThan(s0 + 8);
  expect(meanAbsDiff(a, await demoPixels(page))).toBeGreaterThan(0.5);
  expect(t.errors).toEqual([]);
  expect(await rejections(page)).toEqual([]);
});

interface WidgetView {
  state: string;
  steps: number;
  backend: string | undefined;
  events: string[];
}

const widget = (page: Page, id: string): Promise<WidgetView> =>
  page.locator(id).evaluate((el) => {
    const w = el as HTMLElement & { state: string; steps: number; engine?: { backend: string }; events: string[] };
    return { state: w.state, steps: w.steps, backend: w.engine?.backend, events: [...w.events] };
  });

/** Destroys the shared device under the widgets, then at once sets seed and clicks, as a host might. */
const loseUnderWidget = (page: Page, id: string, seed: string): Promise<void> =>
  page.locator(id).evaluate((el, s) => {
    const w = el as HTMLElement & { engine: { device: GPUDevice } };
    w.engine.device.destroy();
    w.setAttribute('seed', s);
    (w.shadowRoot?.querySelector('.msg') as HTMLElement | null)?.click();
  }, seed);

test('widget: after a device loss both widgets recover on WebGPU; seed and clicks work during and after; nothing reaches the host page', async ({ page }) => {
  const t = await watch(page);
  const euler = '/tests/e2e/fixtures/models/bubbly_0101-euler/model.json';
  await addWidgets(
    page,
    [
      { src: euler, size: '32', backend: 'webgpu', solver: 'euler', seed: '1', 'steps-per-frame': '2' },
      { src: MODEL_URL, size: '32', backend: 'webgpu', solver: 'rk4' },
    ],
    true,
  );
  for (const id of ['#w0', '#w1']) await expect(page.locator(id)).toHaveAttribute('state', 'running', { timeout: 60_000 });
  await expect.poll(async () => (await widget(page, '#w0')).steps, { timeout: 30_000 }).toBeGreaterThan(4);
  const errorsBefore = t.errors.length;
  await loseUnderWidget(page, '#w0', '9');
  // During the loss: a seed change and clicks are taken, not thrown.
  await page.locator('#w1').evaluate((el) => {
    el.setAttribute('seed', '5');
    el.setAttribute('dt', '0.5');
    (el.shadowRoot?.querySelector('.msg') as HTMLElement | null)?.click();
  });
  for (const id of ['#w0', '#w1']) {
    await expect(page.locator(id)).toHaveAttribute('state', 'running', { timeout: 30_000 });
    await expect.poll(async () => (await widget(page, id)).events, { timeout: 30_000 }).toEqual(['nca-ready', 'nca-devicelost', 'nca-ready recovered']);
    expect((await widget(page, id)).backend).toBe('webgpu');
  }
  // The seed and dt set while it recovered are the ones it runs with.
  const w1 = await page.locator('#w1').evaluate((el) => {
    const e = (el as HTMLElement & { engine: { dt: number; solver: string } }).engine;
    return { dt: e.dt, solver: e.solver };
  });
  expect(w1).toEqual({ dt: 0.5, solver: 'rk4' });
  // After recovery it runs on, and answers a new seed: back to step 0, then growing.
  await expect.poll(async () => (await widget(page, '#w0')).steps, { timeout: 30_000 }).toBeGreaterThan(4);
  await page.locator('#w0').evaluate((el) => el.setAttribute('paused', ''));
  await page.locator('#w0').evaluate((el) => el.setAttribute('seed', '2'));
  await expect.poll(async () => (await widget(page, '#w0')).steps, { timeout: 30_000 }).toBe(0);
  await page.locator('#w0').evaluate((el) => el.removeAttribute('paused'));
  await expect.poll(async () => (await widget(page, '#w0')).steps, { timeout: 30_000 }).toBeGreaterThan(2);
  // And a click: Euler at dt 2 diverges; a click on the message restarts it.
  await page.locator('#w0').evaluate((el) => el.setAttribute('dt', '2'));
  await expect(page.locator('#w0')).toHaveAttribute('state', 'diverged', { timeout: 60_000 });
  await page.locator('#w0').locator('.msg').click();
  await expect(page.locator('#w0')).toHaveAttribute('state', 'running');
  expect(t.errors.slice(errorsBefore)).toEqual([]);
  expect(t.warnings.filter((w) => w.includes('GPU device lost'))).toHaveLength(2);
  expect(await rejections(page)).toEqual([]);
});

test('widget: after a device loss it continues from the state it last read back, as the demo does', async ({ page }) => {
  const t = await watch(page);
  await addWidgets(page, [{ src: MODEL_URL, size: '32', backend: 'webgpu', solver: 'rk4' }], true);
  await expect(page.locator('#w0')).toHaveAttribute('state', 'running', { timeout: 60_000 });
  await expect.poll(async () => (await widget(page, '#w0')).steps, { timeout: 30_000 }).toBeGreaterThan(4);
  // Paused, the state stops changing; the Player reads it back within 1.25 periods of 3 s.
  await page.locator('#w0').evaluate((el) => el.setAttribute('paused', ''));
  await page.waitForTimeout(4500);
  const paused = (await widget(page, '#w0')).steps;
  const state = (): Promise<number[]> =>
    page.locator('#w0').evaluate(async (el) => Array.from(await (el as HTMLElement & { engine: { readState(): Promise<Float32Array> } }).engine.readState()));
  const before = await state();
  await page.locator('#w0').evaluate((el) => (el as HTMLElement & { engine: { device: GPUDevice } }).engine.device.destroy());
  await expect.poll(async () => (await widget(page, '#w0')).events, { timeout: 30_000 }).toEqual(['nca-ready', 'nca-devicelost', 'nca-ready recovered']);
  await expect(page.locator('#w0')).toHaveAttribute('state', 'paused');
  // Restored, not restarted: the same step count and the same state, on a new device.
  expect((await widget(page, '#w0')).steps).toBe(paused);
  expect(await state()).toEqual(before);
  expect((await widget(page, '#w0')).backend).toBe('webgpu');
  expect(t.errors).toEqual([]);
  expect(await rejections(page)).toEqual([]);
});

test('widget: when neither a new device nor the CPU engine can be had it shows the error, and a click or a new seed tries again', async ({ page }) => {
  const t = await watch(page);
  // The model without its field.onnx: no CPU engine to fall back on.
  const noOnnx = `${MODEL_URL}?no-onnx`;
  await page.route(`**${noOnnx}`, async (route) => {
    const response = await route.fetch();
    const model = (await response.json()) as { files: Record<string, string> };
    delete model.files['onnx'];
    delete model.files['onnx_sha256'];
    await route.fulfill({ response, json: model });
  });
  await addWidgets(page, [{ src: noOnnx, size: '32', backend: 'webgpu', solver: 'rk4' }], true);
  await expect(page.locator('#w0')).toHaveAttribute('state', 'running', { timeout: 60_000 });
  await page.evaluate(() => {
    const gpu = navigator.gpu as GPU & { realRequestAdapter?: GPU['requestAdapter'] };
    gpu.realRequestAdapter = gpu.requestAdapter.bind(gpu);
    Object.defineProperty(gpu, 'requestAdapter', { configurable: true, value: () => Promise.resolve(null) });
  });
  await loseUnderWidget(page, '#w0', '3');
  await expect(page.locator('#w0')).toHaveAttribute('state', 'error', { timeout: 30_000 });
  await expect(page.locator('#w0').locator('.msg')).toContainText('requestAdapter returned no adapter');
  expect((await widget(page, '#w0')).events).toEqual(['nca-ready', 'nca-devicelost', 'nca-error']);
  // In the error state a click tries again (still no adapter: the error again, as an event).
  await page.locator('#w0').locator('.msg').click();
  await expect.poll(async () => (await widget(page, '#w0')).events.length, { timeout: 30_000 }).toBe(4);
  await expect(page.locator('#w0')).toHaveAttribute('state', 'error');
  // The GPU is back: a new seed rebuilds it on WebGPU.
  await page.evaluate(() => {
    const gpu = navigator.gpu as GPU & { realRequestAdapter?: GPU['requestAdapter'] };
    if (gpu.realRequestAdapter) Object.defineProperty(gpu, 'requestAdapter', { configurable: true, value: gpu.realRequestAdapter });
  });
  await page.locator('#w0').evaluate((el) => el.setAttribute('seed', '4'));
  await expect(page.locator('#w0')).toHaveAttribute('state', 'running', { timeout: 30_000 });
  expect((await widget(page, '#w0')).backend).toBe('webgpu');
  await expect.poll(async () => (await widget(page, '#w0')).steps, { timeout: 30_000 }).toBeGreaterThan(2);
  // Only the widget's own error reports (console.error with each nca-error), no page errors.
  expect(t.errors.every((e) => e.startsWith('<noise-nca>:'))).toBe(true);
  expect(t.errors).toHaveLength(2);
  expect(await rejections(page)).toEqual([]);
});
