import { readFileSync } from 'node:fs';
import { expect, type Page, test } from '@playwright/test';
import { autocorrelation, captureErrors, demoPixels, demoUrl, hook, MANIFEST, MODEL, MODEL_URL, meanAbsDiff, openDemo, setRange, waitStopped, ZOO_MANIFEST } from './helpers.js';

// The demo page (index.html) on the test-only manifest. Most tests run the CPU engine on
// 32 px grids (fast and deterministic); one test covers the WebGPU engine.

const CPU32 = { model: 'bubbly_0101-rk4', backend: 'cpu', size: 32, seed: 7, paused: 1 } as const;

const readState = (page: Page, i = 0): Promise<number[]> => hook(page, (h, k) => h.readState(k), i);
const run = (page: Page, n: number): Promise<void> => hook(page, (h, k) => h.run(k), n);
const steps = (page: Page): Promise<number[]> => hook(page, (h) => h.steps());
const demoState = (page: Page): Promise<Record<string, unknown>> => hook(page, (h) => h.state());
const idle = (page: Page): Promise<void> => hook(page, (h) => h.idle());

function maxAbsDiff(a: number[], b: number[]): number {
  let m = 0;
  for (let i = 0; i < a.length; i++) m = Math.max(m, Math.abs((a[i] ?? 0) - (b[i] ?? 0)));
  return m;
}

test('loads with no console errors and grows a texture from noise (CPU engine)', async ({ page }) => {
  const errors = captureErrors(page);
  // Opened paused so the seed is read at step 0 (a playing page may already have stepped).
  await openDemo(page, { model: 'bubbly_0101-rk4', backend: 'cpu', size: 64, seed: 7, stop: 48, paused: 1 });
  expect(await steps(page)).toEqual([0]);
  const noise = await demoPixels(page).then((p) => autocorrelation(p));
  await page.locator('#play').click();
  await waitStopped(page, 48);
  const grown = autocorrelation(await demoPixels(page));
  // The seed is per-cell noise (autocorrelation ~0); the grown texture has structure.
  expect(Math.abs(noise)).toBeLessThan(0.1);
  expect(grown).toBeGreaterThan(0.4);
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'cpu');
  await expect(page.locator('#status')).toContainText('CPU');
  expect(errors).toEqual([]);
});

test('opens on the first model of the manifest when none is named', async ({ page }) => {
  const errors = captureErrors(page);
  await page.goto(`/index.html?manifest=${MANIFEST}&size=32`);
  await expect(page.locator('body')).toHaveAttribute('data-ready', '1', { timeout: 60_000 });
  await expect(page.locator('.model[aria-selected="true"]')).toHaveAttribute('data-id', 'bubbly_0101-rk4');
  await expect.poll(async () => (await steps(page))[0] ?? 0, { timeout: 30_000 }).toBeGreaterThan(3);
  // auto on a software adapter picks the CPU engine and says why.
  await expect(page.locator('#engine-info')).toContainText(/software fallback|no WebGPU|gave no adapter/);
  expect(errors).toEqual([]);
});

test('WebGPU engine: grows the texture, matches the CPU engine, never fetches onnxruntime', async ({ page }) => {
  const errors = captureErrors(page);
  const ort: string[] = [];
  page.on('request', (r) => {
    if (/onnxruntime|ort-wasm|\.wasm/.test(r.url())) ort.push(r.url());
  });
  await openDemo(page, { model: 'bubbly_0101-euler', backend: 'webgpu', solver: 'euler', size: 32, seed: 3, stop: 40 });
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'webgpu');
  await expect(page.locator('#engine-info')).toContainText('WebGPU engine');
  await waitStopped(page, 40);
  expect(autocorrelation(await demoPixels(page))).toBeGreaterThan(0.3);
  const gpu = await readState(page);
  expect(ort).toEqual([]);
  // The same run on the CPU engine.
  await page.locator('#backend').selectOption('cpu');
  await idle(page);
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'cpu');
  await run(page, 40);
  expect(maxAbsDiff(gpu, await readState(page))).toBeLessThan(1e-3);
  expect(ort.length).toBeGreaterThan(0);
  expect(errors).toEqual([]);
});

test('missing and empty manifests show a clear message', async ({ page }) => {
  await page.goto('/index.html?manifest=/tests/e2e/fixtures/no-such-manifest.json');
  await expect(page.locator('body')).toHaveAttribute('data-ready', 'error');
  await expect(page.locator('#status')).toContainText('No models to show');
  await expect(page.locator('#status')).toContainText('missing');
  await expect(page.locator('#app')).toBeHidden();
  await page.goto('/index.html?manifest=/tests/e2e/fixtures/empty-manifest.json');
  await expect(page.locator('body')).toHaveAttribute('data-ready', 'error');
  await expect(page.locator('#status')).toContainText('lists none yet');
});

test('a server that stalls: the manifest and a model give up at the 30 s deadline, the page says which URL', async ({ page }) => {
  // The requests are taken and never answered; a fake clock runs the deadline's 30 s at once.
  await page.clock.install();
  await page.route(
    (url) => url.pathname.endsWith('/stalled-manifest.json'),
    () => undefined,
  );
  await page.goto('/index.html?manifest=/tests/e2e/fixtures/stalled-manifest.json');
  await page.clock.runFor(31_000);
  await expect(page.locator('body')).toHaveAttribute('data-ready', 'error');
  await expect(page.locator('#status')).toContainText('stalled-manifest.json: not received within 30 s (the request was aborted)');
  await page.route(
    (url) => url.pathname === MODEL_URL,
    () => undefined,
  );
  await page.goto(demoUrl({ model: MODEL, backend: 'cpu', size: 32 }));
  await expect(page.locator('#status')).not.toContainText('not received', { timeout: 5000 });
  await page.clock.runFor(31_000);
  await expect(page.locator('#status')).toContainText(`${MODEL_URL}: not received within 30 s (the request was aborted)`);
});

test('hostile manifests are refused: another origin, a path leaving the folder', async ({ page }) => {
  const requests: string[] = [];
  page.on('request', (r) => requests.push(r.url()));
  for (const manifest of ['https://evil.example/manifest.json', '%5C%5Cevil.example%5Cmanifest.json', '%20https://evil.example/m.json']) {
    await page.goto(`/index.html?manifest=${manifest}`);
    await expect(page.locator('body')).toHaveAttribute('data-ready', 'error');
    await expect(page.locator('#status')).toContainText("is not on this page's origin");
  }
  expect(requests.filter((u) => !u.startsWith(new URL(page.url()).origin))).toEqual([]);
  await page.route(
    (url) => url.pathname.endsWith('/hostile-manifest.json'),
    (route) => route.fulfill({ json: { version: 1, models: [{ id: 'x', path: '..\\..\\evil/model.json' }] } }),
  );
  await page.goto('/index.html?manifest=/tests/e2e/fixtures/hostile-manifest.json');
  await expect(page.locator('#status')).toContainText('models[0].path: must be a relative path');
});

test('thumbnails come through the capped fetch, as PNG blobs', async ({ page }) => {
  await openDemo(page, CPU32);
  const img = page.locator('.model-group img').first();
  await expect(img).toHaveAttribute('src', /^blob:/);
  await expect.poll(() => img.evaluate((e) => (e as HTMLImageElement).naturalWidth)).toBeGreaterThan(0);
});

test('model picker: one card per texture with its training solvers; an older manifest (no groups) still loads; picking one loads it', async ({ page }) => {
  await openDemo(page, CPU32);
  const cards = page.locator('.model-group');
  await expect(cards).toHaveCount(2);
  await expect(page.locator('.model')).toHaveCount(3);
  // The texture's readable name, with the dataset's id on the secondary line.
  await expect(cards.nth(0).locator('strong')).toHaveText('Bubbly');
  await expect(cards.nth(0).locator('.group-detail')).toHaveText(/^bubbly_0101\b/);
  await expect(cards.nth(0).locator('.model')).toHaveText(['Euler', 'RK4']);
  await expect(cards.nth(0)).toHaveAttribute('data-selected', '');
  await expect(cards.nth(0).locator('.training')).toHaveText('trained rk4 · dt 1 · 150 it · loss 10.03');
  await expect(cards.nth(0).locator('.model[data-id="bubbly_0101-euler"]')).toHaveAttribute(
    'title',
    'bubbly_0101-euler: trained with Euler, dt 1, 150 iterations, final loss 8.291',
  );
  await expect(cards.nth(0).locator('img')).toHaveJSProperty('complete', true);
  expect(
    await cards
      .nth(0)
      .locator('img')
      .evaluate((i) => (i as HTMLImageElement).naturalWidth),
  ).toBeGreaterThan(0);
  await run(page, 8);
  const bubbly = await readState(page);
  await page.locator('.model[data-id="dotted_0201-rk4"]').click();
  await idle(page);
  await expect(page.locator('.model[aria-selected="true"]')).toHaveAttribute('data-id', 'dotted_0201-rk4');
  await expect(cards.nth(1)).toHaveAttribute('data-selected', '');
  await expect(cards.nth(0)).not.toHaveAttribute('data-selected', '');
  expect(page.url()).toContain('model=dotted_0201-rk4');
  await run(page, 8);
  expect(maxAbsDiff(bubbly, await readState(page))).toBeGreaterThan(0.05);
});

test('zoo manifest: a card per texture, a button per training solver in tableau order; one click switches the model and the URL', async ({ page }) => {
  const errors = captureErrors(page);
  await openDemo(page, { ...CPU32, manifest: ZOO_MANIFEST, model: 'bubbly_0101-euler-64px' });
  const cards = page.locator('.model-group');
  await expect(cards).toHaveCount(2);
  await expect(cards.locator('strong')).toHaveText(['Bubbly', 'Dotted']);
  await expect(cards.nth(0).locator('.group-detail')).toHaveText('bubbly_0101 · 64 px · noise 1');
  for (const card of [cards.nth(0), cards.nth(1)]) await expect(card.locator('.model')).toHaveText(['Euler', 'Heun', 'RK4']);
  await expect(cards.nth(0)).toHaveAttribute('aria-labelledby', 'model-group-0 model-group-0-detail');
  await expect(page.getByRole('group', { name: 'Bubbly bubbly_0101 · 64 px · noise 1' }).getByRole('option')).toHaveCount(3);
  await expect(page.locator('.model[aria-selected="true"]')).toHaveCount(1);
  await expect(page.locator('.model[aria-selected="true"]')).toHaveAttribute('data-id', 'bubbly_0101-euler-64px');
  await run(page, 8);
  const euler = await readState(page);
  await cards.nth(0).getByRole('option', { name: /^RK4,/ }).click();
  await idle(page);
  await expect(page.locator('.model[aria-selected="true"]')).toHaveAttribute('data-id', 'bubbly_0101-rk4-64px');
  expect(new URL(page.url()).searchParams.get('model')).toBe('bubbly_0101-rk4-64px');
  // The test solver follows the new model's training solver.
  await expect(page.locator('#solver')).toHaveValue('rk4');
  await expect(cards.nth(0).locator('.training')).toHaveText('trained rk4 · dt 1 · 150 it · loss 10.03');
  await run(page, 8);
  expect(maxAbsDiff(euler, await readState(page))).toBeGreaterThan(0.05);
  expect(errors).toEqual([]);
});

test('model picker keyboard: one tab stop, arrows move, Enter and Space pick (Space does not toggle play)', async ({ page }) => {
  await openDemo(page, { ...CPU32, manifest: ZOO_MANIFEST, model: 'bubbly_0101-heun-64px' });
  const tabStops = page.locator('#model-list [tabindex="0"]');
  await expect(tabStops).toHaveCount(1);
  await expect(tabStops).toHaveAttribute('data-id', 'bubbly_0101-heun-64px');
  await page.locator('.model[data-id="bubbly_0101-heun-64px"]').focus();
  await page.keyboard.press('ArrowRight');
  await expect(page.locator('.model[data-id="bubbly_0101-rk4-64px"]')).toBeFocused();
  await page.keyboard.press('ArrowDown');
  await expect(page.locator('.model[data-id="dotted_0201-rk4-64px"]')).toBeFocused();
  await expect(tabStops).toHaveCount(1);
  await page.keyboard.press('Home');
  await expect(page.locator('.model[data-id="bubbly_0101-euler-64px"]')).toBeFocused();
  await page.keyboard.press('Enter');
  await idle(page);
  await expect(page.locator('.model[aria-selected="true"]')).toHaveAttribute('data-id', 'bubbly_0101-euler-64px');
  await page.keyboard.press('End');
  await page.keyboard.press('ArrowLeft');
  await expect(page.locator('.model[data-id="dotted_0201-heun-64px"]')).toBeFocused();
  await page.keyboard.press(' ');
  await idle(page);
  await expect(page.locator('.model[aria-selected="true"]')).toHaveAttribute('data-id', 'dotted_0201-heun-64px');
  expect(page.url()).toContain('model=dotted_0201-heun-64px');
  await expect(page.locator('body')).toHaveAttribute('data-playing', '0');
});

test('only the selected model is downloaded at load; another is fetched when picked', async ({ page }) => {
  const fetched: string[] = [];
  page.on('request', (r) => {
    const path = new URL(r.url()).pathname;
    if (/\/(model\.json|field\.onnx|target\.png)$/.test(path)) fetched.push(path.replace('/tests/e2e/fixtures/models/', ''));
  });
  await openDemo(page, { ...CPU32, manifest: ZOO_MANIFEST, model: 'bubbly_0101-rk4-64px' });
  await idle(page);
  const models = (): string[] => fetched.filter((p) => !p.endsWith('target.png'));
  expect(models()).toEqual(['bubbly_0101-rk4/model.json', 'bubbly_0101-rk4/field.onnx']);
  // One thumbnail per card, not per model.
  expect(fetched.filter((p) => p.endsWith('target.png')).length).toBeLessThanOrEqual(2);
  await page.locator('.model[data-id="dotted_0201-euler-64px"]').click();
  await idle(page);
  expect(models()).toEqual(['bubbly_0101-rk4/model.json', 'bubbly_0101-rk4/field.onnx', 'dotted_0201-rk4/model.json', 'dotted_0201-rk4/field.onnx']);
});

test('test solver and dt change the integration', async ({ page }) => {
  await openDemo(page, CPU32);
  const solvers = await page.locator('#solver option').evaluateAll((o) => o.map((x) => (x as HTMLOptionElement).value));
  expect(solvers).toEqual(['euler', 'heun', 'midpoint', 'ralston', 'ssprk3', 'rk4', 'bs3', 'dopri5']);
  const seed = await readState(page);
  await run(page, 4);
  const rk4 = await readState(page);
  await page.locator('#solver').selectOption('euler');
  await page.locator('#reset').click();
  await run(page, 4);
  const euler = await readState(page);
  expect(maxAbsDiff(rk4, euler)).toBeGreaterThan(1e-3);
  await expect(page.locator('#label-a')).toHaveText('euler · dt 1');
  // dt on a log slider: 10^-1 = 0.1, and a smaller dt moves the state less in 4 steps.
  await setRange(page, '#dt', -1);
  await expect(page.locator('#dt-value')).toHaveText('0.1');
  expect(page.url()).toContain('dt=0.1');
  await page.locator('#reset').click();
  await run(page, 4);
  const small = await readState(page);
  expect(maxAbsDiff(small, seed)).toBeLessThan(maxAbsDiff(euler, seed));
  await setRange(page, '#dt', -2);
  await expect(page.locator('#dt-value')).toHaveText('0.01');
  await setRange(page, '#dt', Math.log10(0.5));
  await expect(page.locator('#dt-value')).toHaveText('0.5');
});

test('play, pause, single step, steps per frame, FPS and steps/s', async ({ page }) => {
  await openDemo(page, CPU32);
  const before = (await steps(page))[0];
  await page.waitForTimeout(400);
  expect((await steps(page))[0]).toBe(before);
  await page.locator('#step').click();
  await idle(page);
  expect((await steps(page))[0]).toBe((before ?? 0) + 1);
  await page.locator('#spf').fill('4');
  await page.locator('#spf').dispatchEvent('change');
  await page.locator('#reset').click();
  await page.locator('#play').click();
  await expect(page.locator('#play')).toHaveText('Pause');
  await expect.poll(async () => (await steps(page))[0] ?? 0, { timeout: 20_000 }).toBeGreaterThanOrEqual(12);
  await expect
    .poll(async () => Math.min(Number(await page.locator('#sps').textContent()), Number(await page.locator('#fps').textContent())), { timeout: 10_000 })
    .toBeGreaterThan(0);
  await page.locator('#play').click();
  await idle(page);
  const n = (await steps(page))[0] ?? 0;
  expect(n % 4).toBe(0);
  await page.waitForTimeout(300);
  expect((await steps(page))[0]).toBe(n);
});

test('reset with a seed re-seeds the state', async ({ page }) => {
  await openDemo(page, CPU32);
  const seven = await readState(page);
  await run(page, 3);
  await page.locator('#seed').fill('11');
  await page.locator('#reset').click();
  await idle(page);
  expect((await steps(page))[0]).toBe(0);
  const eleven = await readState(page);
  expect(maxAbsDiff(seven, eleven)).toBeGreaterThan(0.1);
  expect(page.url()).toContain('seed=11');
  await page.locator('#seed').fill('7');
  await page.locator('#reset').click();
  expect(maxAbsDiff(seven, await readState(page))).toBe(0);
});

test('grid size, zoom and grid spacing dx, dy', async ({ page }) => {
  await openDemo(page, CPU32);
  await page.locator('#size').selectOption('48');
  await idle(page);
  const canvas = page.locator('#box-a canvas');
  await expect(canvas).toHaveAttribute('width', '48');
  expect((await readState(page)).length).toBe(12 * 48 * 48);
  await page.locator('#zoom').selectOption('4');
  expect((await canvas.boundingBox())?.width).toBe(192);
  await page.locator('#zoom').selectOption('2');
  expect((await canvas.boundingBox())?.width).toBe(96);
  await run(page, 3);
  const iso = await readState(page);
  await page.locator('#dx').fill('2');
  await page.locator('#dx').dispatchEvent('change');
  await page.locator('#reset').click();
  await run(page, 3);
  const aniso = await readState(page);
  expect(maxAbsDiff(iso, aniso)).toBeGreaterThan(1e-3);
  expect(page.url()).toMatch(/dx=2/);
  expect(page.url()).toMatch(/size=48/);
  expect(page.url()).toMatch(/zoom=2/);
});

test('erase brush puts cells back to noise around the pointer only', async ({ page }) => {
  await openDemo(page, { ...CPU32, zoom: 4 });
  await run(page, 16);
  const before = await readState(page);
  await page.locator('#brush').check();
  await page.locator('#brush-radius').fill('3');
  const box = await page.locator('#box-a canvas').boundingBox();
  if (!box) throw new Error('no canvas');
  // Cell (10, 20) at zoom 4.
  await page.mouse.click(box.x + 10 * 4 + 2, box.y + 20 * 4 + 2);
  await idle(page);
  const after = await readState(page);
  const plane = 32 * 32;
  const changed = new Set<number>();
  for (let i = 0; i < after.length; i++) if (after[i] !== before[i]) changed.add(i % plane);
  // A disc of radius 3: 29 cells, all within 3 of (10, 20).
  expect(changed.size).toBe(29);
  for (const p of changed) expect(((p % 32) - 10) ** 2 + (Math.floor(p / 32) - 20) ** 2).toBeLessThanOrEqual(9);
  // Noise: every value of an erased cell in [-0.5, 0.5) * noise_level (1).
  for (const p of changed) for (let c = 0; c < 12; c++) expect(Math.abs(after[c * plane + p] ?? 9)).toBeLessThanOrEqual(0.5);
  expect((await steps(page))[0]).toBe(16);
});

test('channel view shows one channel as grey', async ({ page }) => {
  await openDemo(page, CPU32);
  await run(page, 8);
  const rgb = await demoPixels(page);
  await expect(page.locator('#view option')).toHaveCount(13);
  await page.locator('#view').selectOption('5');
  await idle(page);
  const ch = await demoPixels(page);
  for (let i = 0; i < ch.data.length; i += 4) {
    expect(ch.data[i]).toBe(ch.data[i + 1]);
    expect(ch.data[i]).toBe(ch.data[i + 2]);
  }
  expect(meanAbsDiff(rgb, ch)).toBeGreaterThan(1);
  // Channel 5 at s + 0.5, as the state says.
  const s = await readState(page);
  const expected = Math.round(Math.min(1, Math.max(0, (s[5 * 1024] ?? 0) + 0.5)) * 255);
  expect(Math.abs((ch.data[0] ?? 0) - expected)).toBeLessThanOrEqual(1);
  expect(page.url()).toContain('view=5');
});

test('divergence indicator, and auto-reset', async ({ page }) => {
  // An Euler model with Euler on a 4x finer grid spacing blows up within a few steps.
  await openDemo(page, { ...CPU32, model: 'bubbly_0101-euler', solver: 'euler', dx: 0.25, dy: 0.25 });
  await expect(page.locator('#div-a')).toHaveText('stable');
  await run(page, 10);
  await expect(page.locator('#div-a')).toHaveAttribute('data-diverged', '1');
  await expect(page.locator('#div-a')).toContainText(/diverged at step \d+/);
  await page.locator('#autoreset').check();
  await idle(page);
  await expect(page.locator('#div-a')).toHaveText('stable');
  expect((await steps(page))[0]).toBe(0);
  await run(page, 10);
  await idle(page);
  await expect(page.locator('body')).toHaveAttribute('data-auto-resets', /[1-9]/);
  expect((await steps(page))[0]).toBe(0);
});

test('comparison: same model and seed side by side with two solvers or two dt', async ({ page }) => {
  await openDemo(page, CPU32);
  await page.locator('#compare').check();
  await idle(page);
  await expect(page.locator('#panel-b')).toBeVisible();
  await expect(page.locator('#panel-b canvas')).toHaveCount(1);
  // Same solver and dt: identical panels.
  await page.locator('#solver2').selectOption('rk4');
  await run(page, 4);
  expect(maxAbsDiff(await readState(page, 0), await readState(page, 1))).toBe(0);
  // Two solvers.
  await page.locator('#solver2').selectOption('euler');
  await page.locator('#reset').click();
  await run(page, 4);
  expect(maxAbsDiff(await readState(page, 0), await readState(page, 1))).toBeGreaterThan(1e-3);
  await expect(page.locator('#label-b')).toHaveText('euler · dt 1');
  // Two dt.
  await page.locator('#solver2').selectOption('rk4');
  await setRange(page, '#dt2', Math.log10(0.5));
  await page.locator('#reset').click();
  await run(page, 4);
  expect(maxAbsDiff(await readState(page, 0), await readState(page, 1))).toBeGreaterThan(1e-3);
  await expect(page.locator('#label-b')).toHaveText('rk4 · dt 0.5');
  expect(page.url()).toMatch(/compare=1&solver2=rk4&dt2=0.5/);
  const both = await demoPixels(page);
  expect(both.width).toBe(32 * 2 + 4);
});

test('PNG snapshot downloads the panels', async ({ page }) => {
  await openDemo(page, { ...CPU32, compare: 1, solver2: 'euler' });
  await run(page, 2);
  const download = page.waitForEvent('download');
  await page.locator('#snapshot').click();
  const d = await download;
  expect(d.suggestedFilename()).toBe('noise-nca-bubbly_0101-rk4-rk4-dt1-vs-euler-dt1-seed7-step2.png');
  const path = await d.path();
  const bytes = readFileSync(path);
  expect(bytes.subarray(0, 8)).toEqual(Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]));
  expect(bytes.readUInt32BE(16)).toBe(68); // width: two 32 px panels and a 4 px gap
  expect(bytes.readUInt32BE(20)).toBe(32);
});

test('a snapshot names an adaptive panel by its tolerance, not the dt slider it ignores', async ({ page }) => {
  await openDemo(page, { ...CPU32, compare: 1, solver2: 'dopri5', rtol: 0.0001 });
  await run(page, 1);
  const download = page.waitForEvent('download');
  await page.locator('#snapshot').click();
  expect((await download).suggestedFilename()).toBe('noise-nca-bubbly_0101-rk4-rk4-dt1-vs-dopri5-rtol0.0001-seed7-step1.png');
});

test('keyboard shortcuts', async ({ page }) => {
  await openDemo(page, CPU32);
  await page.locator('h1').click();
  await page.keyboard.press('n');
  await idle(page);
  expect((await steps(page))[0]).toBe(1);
  await page.keyboard.press('2');
  await expect(page.locator('#solver')).toHaveValue('heun');
  await page.keyboard.press('8');
  await expect(page.locator('#solver')).toHaveValue('dopri5');
  await expect(page.locator('#rtol-row')).toBeVisible();
  await page.keyboard.press('9'); // no ninth solver: nothing changes
  await expect(page.locator('#solver')).toHaveValue('dopri5');
  await page.keyboard.press('2');
  await page.keyboard.press('[');
  await expect(page.locator('#dt-value')).toHaveText('0.794');
  await page.keyboard.press('=');
  await expect(page.locator('#zoom')).toHaveValue('4');
  await page.keyboard.press('v');
  await expect(page.locator('#view')).toHaveValue('0');
  await page.keyboard.press('r');
  await idle(page);
  expect((await steps(page))[0]).toBe(0);
  await page.keyboard.press('c');
  await idle(page);
  await expect(page.locator('#panel-b')).toBeVisible();
  await page.keyboard.press(' ');
  await expect(page.locator('body')).toHaveAttribute('data-playing', '1');
  await page.keyboard.press(' ');
  await expect(page.locator('body')).toHaveAttribute('data-playing', '0');
  await page.keyboard.press('b');
  await expect(page.locator('#brush')).toBeChecked();
  const download = page.waitForEvent('download');
  await page.keyboard.press('p');
  expect((await download).suggestedFilename()).toMatch(/^noise-nca-.*\.png$/);
});

test('the URL reflects the state: a link reproduces the view', async ({ page, context }) => {
  await openDemo(page, CPU32);
  await page.locator('.model[data-id="bubbly_0101-euler"]').click();
  await idle(page);
  await page.locator('#solver').selectOption('heun');
  await setRange(page, '#dt', Math.log10(0.5));
  await page.locator('#seed').fill('5');
  await page.locator('#reset').click();
  await page.locator('#zoom').selectOption('2');
  await page.locator('#dy').fill('1.5');
  await page.locator('#dy').dispatchEvent('change');
  await page.locator('#view').selectOption('1');
  await idle(page);
  await run(page, 6);
  const here = await demoPixels(page);
  const url = new URL(page.url());
  for (const [k, v] of [
    ['model', 'bubbly_0101-euler'],
    ['solver', 'heun'],
    ['dt', '0.5'],
    ['seed', '5'],
    ['zoom', '2'],
    ['dy', '1.5'],
    ['view', '1'],
    ['backend', 'cpu'],
    ['size', '32'],
    ['paused', '1'],
  ]) {
    expect(url.searchParams.get(k ?? ''), k).toBe(v);
  }
  const other = await context.newPage();
  await other.goto(`${url.pathname}${url.search}&stop=6`);
  await expect(other.locator('body')).toHaveAttribute('data-ready', '1', { timeout: 60_000 });
  await other.locator('#play').click();
  await waitStopped(other, 6);
  expect(await demoState(other)).toMatchObject({ model: 'bubbly_0101-euler', solver: 'heun', dt: 0.5, seed: 5, dy: 1.5, view: 1 });
  expect(meanAbsDiff(here, await demoPixels(other))).toBe(0);
});
