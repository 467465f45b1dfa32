import { expect, type Page, test } from '@playwright/test';
import { captureErrors, stateAutocorrelation } from '../e2e/helpers.js';

// The consumer project (tests/consumer/project), built by vite from the installed tarball and
// served by its own vite preview: the widget grows a texture from the project's model folder on
// both engines, the runtime API draws into the page's canvas, onnxruntime-web's .wasm can come
// from a folder the site chooses, and the standalone module works from one script tag.

/**
 * The widget at `selector` runs on `backend` and, past 40 steps, has grown a texture: its RGB
 * channels are spatially correlated (noise: about 0).
 */
async function expectGrown(page: Page, selector: string, backend: 'webgpu' | 'cpu'): Promise<void> {
  const el = page.locator(selector);
  await expect(el).toHaveAttribute('state', 'running');
  await expect.poll(() => el.evaluate((w) => (w as HTMLElement & { steps: number }).steps), { timeout: 90_000 }).toBeGreaterThan(40);
  const read = await el.evaluate(async (w) => {
    const e = (w as HTMLElement & { engine: { backend: string; width: number; height: number; readState(): Promise<Float32Array> } }).engine;
    return { backend: e.backend, values: Array.from(await e.readState()), width: e.width, height: e.height };
  });
  expect(read.backend, selector).toBe(backend);
  expect(stateAutocorrelation(read.values, read.width, read.height), selector).toBeGreaterThan(0.3);
}

/** Both of index.html's widgets, the WebGPU one and the CPU one, grow the texture. */
async function expectBothEnginesGrow(page: Page): Promise<void> {
  await expectGrown(page, '#gpu', 'webgpu');
  await expectGrown(page, '#cpu', 'cpu');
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
  // A bubbly texture under its training solver.
  await expectBothEnginesGrow(page);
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
  await expectGrown(page, '#cpu', 'cpu');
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
  await expectBothEnginesGrow(page);
  await expect(page.locator('#api-result')).toHaveText('ok cpu 24 steps, rk4-trained');
  expect(errors).toEqual([]);
});

test('the standalone module by one script tag, its onnxruntime-web beside it', async ({ page }) => {
  const errors = captureErrors(page);
  const wasm = wasmRequests(page);
  await page.goto('/standalone.html');
  await expectGrown(page, '#cpu', 'cpu');
  expect(wasm).toHaveLength(1);
  expect(wasm[0]).toMatch(/^\/noise-nca\/ort-wasm-simd-threaded-[\w-]+\.wasm$/);
  expect(errors).toEqual([]);
});
