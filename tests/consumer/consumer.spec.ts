import { expect, type Page, test } from '@playwright/test';
import { captureErrors, stateAutocorrelation } from '../e2e/helpers.js';

// The consumer project (tests/consumer/project), built by vite from the installed tarball and
// served by its own vite preview: the widget grows a texture from the project's model folder on
// both engines, the runtime API draws into the page's canvas, onnxruntime-web's .wasm can come
// from a folder the site chooses, and the standalone module works from one script tag.

interface Grown {
  state: string;
  backend: string | undefined;
  steps: number;
  correlation: number;
}

/** Waits until the widget has run `steps` steps, then reads its state back. */
async function grown(page: Page, selector: string, steps = 40): Promise<Grown> {
  const el = page.locator(selector);
  await expect(el).toHaveAttribute('state', 'running');
  await expect.poll(() => el.evaluate((w) => (w as HTMLElement & { steps: number }).steps), { timeout: 90_000 }).toBeGreaterThan(steps);
  const read = await el.evaluate(async (w) => {
    const x = w as HTMLElement & { state: string; steps: number; engine: { backend: string; width: number; height: number; readState(): Promise<Float32Array> } };
    return { state: x.state, backend: x.engine.backend, steps: x.steps, values: Array.from(await x.engine.readState()), width: x.engine.width, height: x.engine.height };
  });
  return { state: read.state, backend: read.backend, steps: read.steps, correlation: stateAutocorrelation(read.values, read.width, read.height) };
}

/** The URLs of every .wasm the page fetched. */
function wasmRequests(page: Page): string[] {
  const urls: string[] = [];
  page.on('request', (r) => {
    if (new URL(r.url()).pathname.endsWith('.wasm')) urls.push(new URL(r.url()).pathname);
  });
  return urls;
}

test('the widget from the package grows the texture on WebGPU and on the CPU, and the API draws into a canvas', async ({ page }) => {
  const errors = captureErrors(page);
  const wasm = wasmRequests(page);
  await page.goto('/index.html');
  // A bubbly texture under its training solver: the noise becomes spatially correlated (noise: ~0).
  for (const [id, backend] of [
    ['#gpu', 'webgpu'],
    ['#cpu', 'cpu'],
  ] as const) {
    const g = await grown(page, id);
    expect(g.backend, id).toBe(backend);
    expect(g.correlation, id).toBeGreaterThan(0.3);
  }
  await expect(page.locator('#api-result')).toHaveText('ok cpu 24 steps, rk4-trained');
  // The canvas the API drew into is not blank: its pixels vary.
  const spread = await page.locator('#api').evaluate((c) => {
    const px = (c as HTMLCanvasElement).getContext('2d')?.getImageData(0, 0, 64, 64).data ?? new Uint8ClampedArray();
    let lo = 255;
    let hi = 0;
    for (let i = 0; i < px.length; i += 4) {
      lo = Math.min(lo, px[i] ?? 0);
      hi = Math.max(hi, px[i] ?? 0);
    }
    return hi - lo;
  });
  expect(spread).toBeGreaterThan(30);
  // onnxruntime-web's .wasm came with the build (from the installed package), once.
  expect(wasm).toHaveLength(1);
  expect(wasm[0]).toMatch(/^\/assets\/ort-wasm-simd-threaded-[\w-]+\.wasm$/);
  expect(errors).toEqual([]);
});

test("setCpuWasmLocation: onnxruntime-web's .wasm is fetched from the folder the site chose", async ({ page }) => {
  const errors = captureErrors(page);
  const wasm = wasmRequests(page);
  await page.goto('/hosted.html');
  const g = await grown(page, '#cpu');
  expect(g.backend).toBe('cpu');
  expect(g.correlation).toBeGreaterThan(0.3);
  expect(wasm).toEqual(['/ort-hosted/ort-wasm-simd-threaded.wasm']);
  expect(errors).toEqual([]);
});

test('setCpuWasmLocation at a folder without the .wasm: the widget says the server sent a page, not WebAssembly', async ({ page }) => {
  // vite preview answers a missing file with the site's index.html, as many static hosts do.
  await page.goto('/hosted.html?ort=/nowhere/');
  const el = page.locator('#cpu');
  await expect(el).toHaveAttribute('state', 'error');
  const error = await el.evaluate((w) => (w as HTMLElement & { error?: string }).error);
  expect(error).toContain(
    "the CPU engine could not start: onnxruntime-web's .wasm (http://127.0.0.1:" +
      new URL(page.url()).port +
      '/nowhere/ort-wasm-simd-threaded.wasm, set by setCpuWasmLocation) was answered with an HTML page, not WebAssembly',
  );
});

test("the project's dev server (onnxruntime-web excluded from pre-bundling, as docs/npm-package.md says): both engines grow the texture", async ({ page }) => {
  const errors = captureErrors(page);
  await page.goto(`http://127.0.0.1:${process.env['CONSUMER_DEV_PORT'] ?? 4176}/index.html`);
  for (const [id, backend] of [
    ['#gpu', 'webgpu'],
    ['#cpu', 'cpu'],
  ] as const) {
    const g = await grown(page, id);
    expect(g.backend, id).toBe(backend);
    expect(g.correlation, id).toBeGreaterThan(0.3);
  }
  await expect(page.locator('#api-result')).toHaveText('ok cpu 24 steps, rk4-trained');
  expect(errors).toEqual([]);
});

test('the standalone module by one script tag, its onnxruntime-web beside it', async ({ page }) => {
  const errors = captureErrors(page);
  const wasm = wasmRequests(page);
  await page.goto('/standalone.html');
  const g = await grown(page, '#cpu');
  expect(g.backend).toBe('cpu');
  expect(g.correlation).toBeGreaterThan(0.3);
  expect(wasm).toHaveLength(1);
  expect(wasm[0]).toMatch(/^\/noise-nca\/ort-wasm-simd-threaded-[\w-]+\.wasm$/);
  expect(errors).toEqual([]);
});
