import { expect, test } from '@playwright/test';
import { captureErrors, hook, openDemo, setRange, waitStopped } from './helpers.js';

// Blending two models in the demo (apps/demo/blend.ts): the partner and its amount from the
// controls and the link, the blend brush's painted map, and what the engines then run. At an
// amount of 1 the field is the partner's alone ((1 - 1) f1 + 1 f2 = f2 exactly on the CPU
// engine), so the state must be the partner model's own, bit for bit.

type BlendSeen = { model: string; amount: number | { cells: number; max: number } } | null;
const blendOf = (page: Parameters<typeof hook>[0]): Promise<BlendSeen[]> => hook(page, (h) => (h as unknown as { blend(): BlendSeen[] }).blend());

test('at amount 1 the blended model grows exactly as the partner alone; the link keeps the partner and the amount', async ({ page }) => {
  const errors = captureErrors(page);
  const common = { backend: 'cpu', size: 32, seed: 3, solver: 'heun', stop: 6 };
  await openDemo(page, { ...common, model: 'bubbly_0101-rk4', blend: 'dotted_0201-rk4', blendamount: 1 });
  await waitStopped(page, 6);
  expect(await blendOf(page)).toEqual([{ model: 'dotted_0201-rk4', amount: 1 }]);
  await expect(page.locator('#blend-model')).toHaveValue('dotted_0201-rk4');
  await expect(page.locator('#blend-summary')).toContainText('at 1.00 everywhere');
  await expect(page.locator('#label-a')).toContainText('blended with');
  await expect(page).toHaveURL(/blend=dotted_0201-rk4&blendamount=1/);
  const blended = await hook(page, (h) => h.readState());
  await openDemo(page, { ...common, model: 'dotted_0201-rk4' });
  await waitStopped(page, 6);
  const partnerAlone = await hook(page, (h) => h.readState());
  expect(blended.length).toBe(12 * 32 * 32);
  expect(blended).toEqual(partnerAlone);
  await openDemo(page, { ...common, model: 'bubbly_0101-rk4' });
  await waitStopped(page, 6);
  const modelAlone = await hook(page, (h) => h.readState());
  expect(modelAlone).not.toEqual(blended);
  expect(errors).toEqual([]);
});

test('on the WebGPU engine too: at amount 1 the state is the partner alone, to 1e-4 (the kernel mixes in float32)', async ({ page }) => {
  const errors = captureErrors(page);
  const common = { backend: 'webgpu', size: 32, seed: 3, solver: 'heun', stop: 6 };
  await openDemo(page, { ...common, model: 'bubbly_0101-rk4', blend: 'dotted_0201-rk4', blendamount: 1 });
  await waitStopped(page, 6);
  expect(await hook(page, (h) => h.backend())).toBe('webgpu');
  const blended = await hook(page, (h) => h.readState());
  await openDemo(page, { ...common, model: 'dotted_0201-rk4' });
  await waitStopped(page, 6);
  const partnerAlone = await hook(page, (h) => h.readState());
  expect(blended.length).toBe(partnerAlone.length);
  expect(Math.max(...blended.map((v, i) => Math.abs(v - (partnerAlone[i] as number))))).toBeLessThanOrEqual(1e-4);
  expect(errors).toEqual([]);
});

test('the slider sets the amount; the blend brush paints a map, Shift-drag paints back out, Clear goes back to the slider everywhere', async ({ page }) => {
  const errors = captureErrors(page);
  await openDemo(page, { model: 'bubbly_0101-rk4', backend: 'cpu', size: 32, zoom: 4, stop: 2 });
  await waitStopped(page, 2);
  expect(await blendOf(page)).toEqual([null]);
  await expect(page.locator('#blend-amount')).toBeDisabled();
  await page.locator('#blend-model').selectOption('bubbly_0101-euler');
  await expect(page.locator('#blend-summary')).toContainText('at 0.50 everywhere');
  await expect.poll(() => blendOf(page)).toEqual([{ model: 'bubbly_0101-euler', amount: 0.5 }]);
  await setRange(page, '#blend-amount', 0.8);
  await expect(page.locator('#blend-amount-value')).toHaveText('0.80');
  expect(await blendOf(page)).toEqual([{ model: 'bubbly_0101-euler', amount: 0.8 }]);
  await expect(page).toHaveURL(/blend=bubbly_0101-euler&blendamount=0.8/);

  // The eraser and the blend brush are one at a time.
  await page.locator('#brush').check();
  await page.locator('#blend-paint').check();
  await expect(page.locator('#brush')).not.toBeChecked();
  await page.locator('#brush-radius').fill('3');
  const box = await page.locator('#box-a canvas').boundingBox();
  if (!box) throw new Error('no canvas');
  const cell = (x: number, y: number): [number, number] => [box.x + ((x + 0.5) / 32) * box.width, box.y + ((y + 0.5) / 32) * box.height];
  await page.mouse.move(...cell(10, 10));
  await page.mouse.down();
  await page.mouse.up();
  await hook(page, (h) => h.idle());
  // A disc of radius 3: 29 cells, each at the slider's 0.8.
  expect(await blendOf(page)).toEqual([{ model: 'bubbly_0101-euler', amount: { cells: 29, max: expect.closeTo(0.8, 6) } }]);
  await expect(page.locator('#blend-summary')).toContainText('in 29 painted cells');
  await page.keyboard.down('Shift');
  await page.mouse.move(...cell(10, 10));
  await page.mouse.down();
  await page.mouse.up();
  await page.keyboard.up('Shift');
  await hook(page, (h) => h.idle());
  expect(await blendOf(page)).toEqual([{ model: 'bubbly_0101-euler', amount: { cells: 0, max: 0 } }]);
  await page.locator('#blend-clear').click();
  expect(await blendOf(page)).toEqual([{ model: 'bubbly_0101-euler', amount: 0.8 }]);
  await expect(page.locator('#blend-clear')).toBeDisabled();
  await page.locator('#blend-model').selectOption('');
  await expect.poll(() => blendOf(page)).toEqual([null]);
  // Nothing to paint without a partner: the blend brush goes off.
  await expect(page.locator('#blend-paint')).not.toBeChecked();
  await expect(page.locator('#blend-paint')).toBeDisabled();
  await expect(page).not.toHaveURL(/blend=/);
  expect(errors).toEqual([]);
});

test('a link naming no model of the page or an amount outside [0, 1] says so and blends nothing', async ({ page }) => {
  await openDemo(page, { model: 'bubbly_0101-rk4', backend: 'cpu', size: 32, stop: 1, blend: 'no-such-model', blendamount: 2 });
  await expect(page.locator('#url-notice')).toContainText('blendamount="2" must be a number in [0, 1]');
  await expect(page.locator('#blend-summary')).toHaveText('blend="no-such-model" is not a model of this page, so nothing is blended');
  expect(await blendOf(page)).toEqual([null]);
  await expect(page).not.toHaveURL(/blend/);
});

test('a partner whose files cannot be had is said in the summary; the shown model runs on alone', async ({ page }) => {
  await page.route('**/dotted_0201-rk4/model.json', (route) => route.fulfill({ status: 404, body: 'gone' }));
  await openDemo(page, { model: 'bubbly_0101-rk4', backend: 'cpu', size: 32, stop: 3, blend: 'dotted_0201-rk4' });
  await waitStopped(page, 3);
  await expect(page.locator('#blend-summary')).toContainText('could not be loaded');
  await expect(page.locator('#blend-summary')).toContainText('404');
  await expect(page.locator('#blend-model')).toHaveValue('');
  expect(await blendOf(page)).toEqual([null]);
  await expect(page).not.toHaveURL(/blend=/);
});
