import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { expect, type Page, test } from '@playwright/test';
import { autocorrelation, captureErrors, demoPixels, hook, openDemo, STATIC } from './helpers.js';

// Bring your own model (apps/demo/user-models.ts): a model folder dropped on the page, or its
// files picked, or a model.json URL, joins the picker as a card marked "yours" and grows on
// both engines; a corrupted one is refused through loadModel's own checks, with the typed
// error shown and the picker unchanged.

const FIXTURES = join(import.meta.dirname, 'fixtures', 'models');
const CPU32 = { model: 'bubbly_0101-rk4', backend: 'cpu', size: 32, seed: 3, paused: 1 } as const;
const file = (model: string, name: string): number[] => [...readFileSync(join(FIXTURES, model, name))];

const run = (page: Page, n: number): Promise<void> => hook(page, (h, k) => h.run(k), n);
const readState = (page: Page): Promise<number[]> => hook(page, (h) => h.readState(0));
const idle = (page: Page): Promise<void> => hook(page, (h) => h.idle());

function maxAbsDiff(a: number[], b: number[]): number {
  let m = 0;
  for (let i = 0; i < a.length; i++) m = Math.max(m, Math.abs((a[i] ?? 0) - (b[i] ?? 0)));
  return m;
}

/** Drops `files` (name -> bytes) on the page's stage, as a drag from the file manager would. */
async function drop(page: Page, files: Record<string, number[]>): Promise<void> {
  await page.evaluate((given) => {
    const dt = new DataTransfer();
    for (const [name, bytes] of Object.entries(given)) dt.items.add(new File([new Uint8Array(bytes)], name));
    const target = document.querySelector('#stage') ?? document.body;
    target.dispatchEvent(new DragEvent('dragover', { dataTransfer: dt, bubbles: true, cancelable: true }));
    target.dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
  }, files);
}

test('a dropped model folder joins the picker and grows on the CPU and WebGPU engines', async ({ page }) => {
  const errors = captureErrors(page);
  await openDemo(page, CPU32);
  const options = await page.locator('.model').count();
  const requests: string[] = [];
  page.on('request', (r) => requests.push(r.url()));
  const euler = 'bubbly_0101-euler';
  await drop(page, { 'model.json': file(euler, 'model.json'), 'field.onnx': file(euler, 'field.onnx'), 'target.png': file(euler, 'target.png') });
  await expect(page.locator('#user-model-status')).toContainText('Added bubbly_0101-euler');
  await expect(page.locator('#user-model-status')).toHaveAttribute('data-kind', 'info');
  const card = page.locator('.model-group[data-user-supplied]');
  await expect(card).toHaveCount(1);
  await expect(card).toContainText('yours');
  await expect(card.locator('img')).toHaveAttribute('src', /^blob:/);
  await expect(page.locator('.model')).toHaveCount(options + 1);
  // Picked at once, with its training solver.
  await expect(page.locator('.model[aria-selected="true"]')).toHaveAttribute('data-id', 'user-1');
  await idle(page);
  expect(await hook(page, (h) => h.state())).toMatchObject({ model: 'user-1' });
  await expect(page.locator('#solver')).toHaveValue('euler');
  // The model came from the dropped files only: nothing of the fixture folder was requested.
  expect(requests.filter((u) => u.includes(euler) || u.includes('local-files'))).toEqual([]);

  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'cpu');
  expect(Math.abs(autocorrelation(await demoPixels(page)))).toBeLessThan(0.1);
  await run(page, 40);
  expect(autocorrelation(await demoPixels(page))).toBeGreaterThan(0.3);
  const cpu = await readState(page);
  await page.locator('#backend').selectOption('webgpu');
  await idle(page);
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'webgpu');
  await run(page, 40);
  expect(maxAbsDiff(cpu, await readState(page))).toBeLessThan(1e-3);

  // Another model picked and back: the user's model is still there until a reload.
  await page.locator('.model[data-id="bubbly_0101-rk4"]').click();
  await idle(page);
  await page.locator('.model[data-id="user-1"]').click();
  await idle(page);
  await expect(page.locator('.model[aria-selected="true"]')).toHaveAttribute('data-id', 'user-1');
  await page.reload();
  await expect(page.locator('body')).toHaveAttribute('data-ready', '1', { timeout: 60_000 });
  await expect(page.locator('.model-group[data-user-supplied]')).toHaveCount(0);
  expect(errors).toEqual([]);
});

test('a model with the wrong field.onnx is refused with its typed error and the picker unchanged', async ({ page }) => {
  const errors = captureErrors(page);
  await openDemo(page, CPU32);
  const before = await page.locator('#model-list').innerHTML();
  // Another model's field.onnx: same size, other weights, so its SHA-256 is not files.onnx_sha256.
  await page.locator('#model-files').setInputFiles([
    { name: 'model.json', mimeType: 'application/json', buffer: Buffer.from(file('bubbly_0101-euler', 'model.json')) },
    { name: 'field.onnx', mimeType: 'application/octet-stream', buffer: Buffer.from(file('dotted_0201-rk4', 'field.onnx')) },
  ]);
  const status = page.locator('#user-model-status');
  await expect(status).toHaveAttribute('data-error', 'OnnxDigestError');
  await expect(status).toHaveAttribute('data-kind', 'error');
  await expect(status).toContainText('Refused model.json: OnnxDigestError');
  expect(await page.locator('#model-list').innerHTML()).toBe(before);

  // Without field.onnx: model.json lists it, so the load fails, naming the missing file.
  await page.locator('#model-files').setInputFiles([{ name: 'model.json', mimeType: 'application/json', buffer: Buffer.from(file('bubbly_0101-euler', 'model.json')) }]);
  await expect(status).toHaveAttribute('data-error', 'ModelFetchError');
  await expect(status).toContainText('field.onnx is not among the files given');
  // No model.json at all.
  await page.locator('#model-files').setInputFiles([{ name: 'weights.bin', mimeType: 'application/octet-stream', buffer: Buffer.from([1, 2, 3]) }]);
  await expect(status).toHaveAttribute('data-error', 'UserModelError');
  await expect(status).toContainText('no model.json among the 1 file(s) given (weights.bin)');
  expect(await page.locator('#model-list').innerHTML()).toBe(before);
  await expect(page.locator('.model[aria-selected="true"]')).toHaveAttribute('data-id', 'bubbly_0101-rk4');
  expect(errors).toEqual([]);
});

test('a model.json URL of this site joins the picker; other schemes and sites without CORS are refused', async ({ page }) => {
  const errors = captureErrors(page);
  await openDemo(page, CPU32);
  const before = await page.locator('#model-list').innerHTML();
  const status = page.locator('#user-model-status');
  const add = async (url: string): Promise<void> => {
    await page.locator('#model-url').fill(url);
    await page.locator('#model-url-form button').click();
  };
  await add('javascript:alert(1)');
  await expect(status).toHaveAttribute('data-error', 'UserModelError');
  await expect(status).toContainText('only http(s) URLs');
  // The static server of the widget pages is another origin and sends no CORS headers.
  await add(`${STATIC}/tests/e2e/fixtures/models/dotted_0201-rk4/model.json`);
  await expect(status).toHaveAttribute('data-error', 'ModelFetchError');
  await expect(status).toContainText('Access-Control-Allow-Origin');
  expect(await page.locator('#model-list').innerHTML()).toBe(before);

  await add('/tests/e2e/fixtures/models/dotted_0201-rk4/model.json');
  await expect(status).toContainText('Added dotted_0201-rk4');
  await expect(page.locator('.model[aria-selected="true"]')).toHaveAttribute('data-id', /^user-\d+$/);
  await expect(page.locator('.model-group[data-user-supplied]')).toContainText('dotted_0201');
  await idle(page);
  await run(page, 8);
  expect(await hook(page, (h) => h.steps())).toEqual([8]);
  expect(errors.filter((e) => !e.includes('CORS') && !e.includes('Failed to load resource'))).toEqual([]);
});

test('a model folder picked with the folder dialog joins the picker, its files found by their paths', async ({ page }) => {
  const errors = captureErrors(page);
  await openDemo(page, CPU32);
  await page.locator('#model-folder').setInputFiles(join(FIXTURES, 'dotted_0201-rk4'));
  await expect(page.locator('#user-model-status')).toContainText('Added dotted_0201-rk4');
  await expect(page.locator('.model-group[data-user-supplied] img')).toHaveAttribute('src', /^blob:/);
  await expect(page.locator('.model[aria-selected="true"]')).toHaveAttribute('data-id', 'user-1');
  await idle(page);
  await run(page, 8);
  expect(await hook(page, (h) => h.steps())).toEqual([8]);
  expect(errors).toEqual([]);
});
