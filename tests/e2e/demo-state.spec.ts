import { readFileSync } from 'node:fs';
import { expect, type Page, test } from '@playwright/test';
import { captureErrors, hook, openDemo, setRange } from './helpers.js';

// The demo shows the state it runs: a panel's badge follows its settings (a diverged panel
// whose solver, dt or perception changes starts again from its seed), a click restarts a
// diverged panel, a dt slider that does not apply is disabled and says why, and a model the
// manifest does not list is named in the notice. On the CPU engine at 32 px: at grid spacing
// 0.4 the RK4-trained model runs stable under RK4 while forward Euler at dt 1 leaves the
// divergence bound within 20 steps.

const DIVERGING_B = { model: 'bubbly_0101-rk4', backend: 'cpu', size: 32, seed: 7, paused: 1, compare: 1, solver2: 'euler', dx: 0.4, dy: 0.4 } as const;

const run = (page: Page, n: number): Promise<void> => hook(page, (h, k) => h.run(k), n);
const steps = (page: Page): Promise<number[]> => hook(page, (h) => h.steps());
const idle = (page: Page): Promise<void> => hook(page, (h) => h.idle());

async function divergeB(page: Page): Promise<void> {
  await openDemo(page, DIVERGING_B);
  await run(page, 20);
  await expect(page.locator('#div-b')).toHaveAttribute('data-diverged', '1');
  await expect(page.locator('#div-b')).toHaveText(/^diverged at step \d+ \(overflow\): click the panel to restart it$/);
  await expect(page.locator('#div-a')).toHaveText('stable');
}

test('a diverged panel whose solver changes starts again from its seed, and its badge follows; the other panel runs on', async ({ page }) => {
  const errors = captureErrors(page);
  await divergeB(page);
  await page.locator('#solver2').selectOption('rk4');
  await idle(page);
  await expect(page.locator('#label-b')).toHaveText('rk4 · dt 1');
  await expect(page.locator('#div-b')).toHaveText('stable');
  expect(await steps(page)).toEqual([20, 0]);
  // Both panels now run RK4 from the same seed, panel B 20 steps behind: both stay stable.
  await run(page, 20);
  await expect(page.locator('#div-b')).toHaveText('stable');
  await expect(page.locator('#div-a')).toHaveText('stable');
  expect(errors).toEqual([]);
});

test('a diverged panel restarts when its dt or the perception changes', async ({ page }) => {
  await divergeB(page);
  await setRange(page, '#dt2', Math.log10(0.5));
  await idle(page);
  await expect(page.locator('#div-b')).toHaveText('stable');
  expect((await steps(page))[1]).toBe(0);
  // A running panel takes a new dt where it is, with no restart.
  await run(page, 5);
  await setRange(page, '#dt2', 0);
  await idle(page);
  expect(await steps(page)).toEqual([25, 5]);
  // Diverged again (from the seed), a rotation restarts it.
  await divergeB(page);
  await setRange(page, '#rotation', 30);
  await idle(page);
  await expect(page.locator('#div-b')).toHaveText('stable');
  expect((await steps(page))[1]).toBe(0);
  await expect(page.locator('#div-a')).toHaveText('stable');
});

test('a click on a diverged panel restarts it (also with the brush on); a click on a running panel does nothing', async ({ page }) => {
  await divergeB(page);
  const canvasB = page.locator('#box-b canvas');
  await expect(canvasB).toHaveAttribute('title', 'diverged: click to restart from the seed');
  await page.locator('#box-a canvas').click();
  await idle(page);
  expect(await steps(page)).toEqual([20, 20]);
  await page.locator('#brush').check();
  await canvasB.click();
  await idle(page);
  await expect(page.locator('#div-b')).toHaveText('stable');
  await expect(canvasB).toHaveAttribute('title', '');
  expect(await steps(page)).toEqual([20, 0]);
  // The brush did not write into the restarted panel: it is its seed's noise, bit for bit.
  const restarted = await hook(page, (h) => h.readState(1));
  await page.locator('#reset').click();
  await idle(page);
  expect(await hook(page, (h) => h.readState(1))).toEqual(restarted);
});

test('the dt slider is disabled under an adaptive solver and says why; so is the second one', async ({ page }) => {
  await openDemo(page, { model: 'bubbly_0101-rk4', backend: 'cpu', size: 32, seed: 7, paused: 1, compare: 1 });
  await expect(page.locator('#dt')).toBeEnabled();
  await expect(page.locator('#dt-hint')).toBeHidden();
  await page.locator('#solver').selectOption('dopri5');
  await expect(page.locator('#dt')).toBeDisabled();
  await expect(page.locator('#dt-hint')).toBeVisible();
  await expect(page.locator('#dt-hint')).toHaveText(/an adaptive solver chooses its own steps/);
  // The hint is the slider's description for a screen reader.
  await expect(page.locator('#dt')).toHaveAccessibleDescription(/dt does not apply: an adaptive solver chooses its own steps/);
  await expect(page.locator('#dt2')).toBeEnabled();
  await page.locator('#solver2').selectOption('bs3');
  await expect(page.locator('#dt2')).toBeDisabled();
  await expect(page.locator('#dt2-hint')).toBeVisible();
  await page.locator('#solver').selectOption('rk4');
  await expect(page.locator('#dt')).toBeEnabled();
  await expect(page.locator('#dt-hint')).toBeHidden();
});

test('a model the manifest does not list: the first model runs and the notice names the one asked for', async ({ page }) => {
  await openDemo(page, { model: 'nope', backend: 'cpu', size: 32, paused: 1 });
  const notice = page.locator('#url-notice');
  await expect(notice).toBeVisible();
  await expect(notice).toHaveAttribute('data-ignored', 'model');
  await expect(notice).toContainText('model="nope" is not in /tests/e2e/fixtures/manifest.json, so the first model,');
  expect(new URL(page.url()).searchParams.get('model')).not.toBe('nope');
  // A model added to the page (user-N) is gone after a reload, and the notice says why.
  await openDemo(page, { model: 'user-1', backend: 'cpu', size: 32, paused: 1, seed: 'x' });
  await expect(notice).toContainText('a model you add stays only until the page is reloaded');
  // The other ignored values of the link are still named beside it.
  await expect(notice).toHaveAttribute('data-ignored', 'seed model');
});

test("what runs is named: each panel's caption and the page's title give the model, the engine's why is a click away", async ({ page }) => {
  await openDemo(page, { model: 'bubbly_0101-rk4', backend: 'cpu', size: 32, seed: 7, paused: 1, compare: 1, solver2: 'euler' });
  // The test manifest does not list the models' training size, so the caption leaves it out.
  await expect(page.locator('#model-a')).toHaveText('Bubbly · RK4-trained');
  await expect(page.locator('#model-b')).toHaveText('Bubbly · RK4-trained');
  await expect(page.locator('#label-b')).toHaveText('euler · dt 1');
  await expect(page).toHaveTitle('Bubbly · RK4-trained · Noise-NCA solver lab');
  await expect(page.locator('#status')).toHaveText('Running on the CPU engine');
  await expect(page.locator('#engine-summary')).toHaveText(/^CPU engine \(wasm\) · (one thread|\d threads)$/);
  await expect(page.locator('#engine-info')).toBeHidden();
  await page.locator('#engine-summary').click();
  await expect(page.locator('#engine-info')).toBeVisible();
  await expect(page.locator('#engine-info')).toContainText('engine: CPU engine (onnxruntime-web wasm), as selected');
  await page.locator('.model[data-id="dotted_0201-rk4"]').click();
  await idle(page);
  await expect(page.locator('#model-a')).toHaveText('Dotted · RK4-trained');
  await expect(page).toHaveTitle('Dotted · RK4-trained · Noise-NCA solver lab');
});

test("while a model's files arrive the panels say which model is loading", async ({ page }) => {
  await openDemo(page, { model: 'bubbly_0101-rk4', backend: 'cpu', size: 32, seed: 7, paused: 1 });
  let release: () => void = () => undefined;
  const held = new Promise<void>((r) => {
    release = r;
  });
  await page.route('**/dotted_0201-rk4/model.json', async (route) => {
    await held;
    await route.continue();
  });
  await page.locator('.model[data-id="dotted_0201-rk4"]').click();
  await expect(page.locator('#loading')).toBeVisible();
  await expect(page.locator('#loading')).toHaveText(/Loading Dotted · RK4-trained…/);
  await expect(page.locator('body')).toHaveAttribute('data-loading', '1');
  release();
  await idle(page);
  await expect(page.locator('#loading')).toBeHidden();
  await expect(page.locator('body')).not.toHaveAttribute('data-loading', '1');
  await expect(page.locator('#model-a')).toHaveText('Dotted · RK4-trained');
});

test('the selected card is kept in view in the picker column, without scrolling the page', async ({ page }) => {
  // The bundled manifest: 13 cards, more than the column shows at 1280 x 900.
  const manifest = JSON.parse(readFileSync('public/models/manifest.json', 'utf8')) as { models: { id: string }[] };
  const last = manifest.models.at(-1)?.id ?? '';
  await page.goto(`/index.html?backend=cpu&size=32&paused=1&model=${last}`);
  await expect(page.locator('body')).toHaveAttribute('data-ready', '1', { timeout: 60_000 });
  const card = page.locator('.model-group[data-selected]');
  await expect(card).toBeInViewport({ ratio: 0.9 });
  expect(await page.evaluate(() => window.scrollY)).toBe(0);
  expect(await page.locator('#models').evaluate((m) => m.scrollTop)).toBeGreaterThan(0);
  // A user who scrolls the list back up keeps it there when another control changes.
  await page.locator('#models').evaluate((m) => {
    m.scrollTop = 0;
  });
  await setRange(page, '#dt', Math.log10(0.5));
  await idle(page);
  expect(await page.locator('#models').evaluate((m) => m.scrollTop)).toBe(0);
});

test('the training image beside the grown texture: a toggle, in the link, at the panels size', async ({ page }) => {
  await openDemo(page, { model: 'bubbly_0101-rk4', backend: 'cpu', size: 32, zoom: 2, seed: 7, paused: 1 });
  await expect(page.locator('#panel-target')).toBeHidden();
  await page.locator('#show-target').check();
  await expect(page.locator('#panel-target')).toBeVisible();
  // The image is fetched through the capped fetch and given its src after: an <img> without a src is already "complete".
  await expect.poll(() => page.locator('#target-image').evaluate((i) => (i as HTMLImageElement).complete && (i as HTMLImageElement).naturalWidth)).toBeGreaterThan(0);
  expect(await page.locator('#target-image').evaluate((i) => i.getBoundingClientRect().width)).toBe(64);
  await expect(page.locator('#target-caption')).toHaveText('the training image (bubbly_0101.jpg)');
  expect(new URL(page.url()).searchParams.get('target')).toBe('1');
  // Another model brings its own image.
  const first = await page.locator('#target-image').getAttribute('src');
  await page.locator('.model[data-id="dotted_0201-rk4"]').click();
  await idle(page);
  await expect(page.locator('#target-caption')).toHaveText('the training image (dotted_0201.jpg)');
  await expect.poll(() => page.locator('#target-image').getAttribute('src')).not.toBe(first);
  await page.locator('#show-target').uncheck();
  await expect(page.locator('#panel-target')).toBeHidden();
  expect(new URL(page.url()).searchParams.get('target')).toBeNull();
});

test('one card per texture: its sizes and noise levels are rows inside it, Up and Down move between them', async ({ page }) => {
  const manifest = JSON.parse(readFileSync('public/models/manifest.json', 'utf8')) as { models: { id: string; texture: string; group: string }[] };
  const textures = new Set(manifest.models.map((m) => m.texture));
  const bubbly = new Set(manifest.models.filter((m) => m.texture === 'bubbly_0101.jpg').map((m) => m.group));
  await page.goto('/index.html?backend=cpu&size=32&paused=1');
  await expect(page.locator('body')).toHaveAttribute('data-ready', '1', { timeout: 60_000 });
  await expect(page.locator('.model-group')).toHaveCount(textures.size);
  const card = page.locator('.model-group', { has: page.locator('strong', { hasText: /^Bubbly$/ }) });
  await expect(card.locator('.solvers')).toHaveCount(bubbly.size);
  await expect(card.locator('.variant')).toHaveText([...bubbly].map((g) => g.split(' · ').slice(1).join(' · ')));
  // From the first row's RK4 down to the next row's RK4.
  const rows = card.locator('.solvers');
  await rows.nth(0).getByRole('option', { name: /^RK4,/ }).focus();
  await page.keyboard.press('ArrowDown');
  const focused = page.locator('.model:focus');
  await expect(focused).toHaveAttribute('data-solver', 'rk4');
  expect(await rows.nth(1).locator('.model:focus').count()).toBe(1);
});

test('Copy link puts the current view in the clipboard; without clipboard access it says where the link is', async ({ page, context }) => {
  await context.grantPermissions(['clipboard-read', 'clipboard-write']);
  await openDemo(page, { model: 'dotted_0201-rk4', backend: 'cpu', size: 32, seed: 7, paused: 1, compare: 1, solver2: 'heun' });
  await page.locator('#copy-link').click();
  await expect(page.locator('#copy-link-status')).toHaveText('Link copied: it opens this view.');
  const copied = await page.evaluate(() => navigator.clipboard.readText());
  expect(copied).toBe(page.url());
  expect(new URL(copied).searchParams.get('solver2')).toBe('heun');
  // A browser that refuses.
  await page.evaluate(() => {
    Object.defineProperty(navigator.clipboard, 'writeText', { value: () => Promise.reject(new Error('denied')) });
  });
  await page.locator('#copy-link').click();
  await expect(page.locator('#copy-link-status')).toHaveText('The link could not be copied (denied); the address bar holds it.');
});

test("the status line gives the engine choice's cause in one clause; the whole reason is under engine", async ({ page }) => {
  // backend auto on SwiftShader: the CPU engine, because the adapter is a software fallback.
  await openDemo(page, { model: 'bubbly_0101-rk4', size: 32, seed: 7, paused: 1 });
  await expect(page.locator('#status')).toHaveText(/^Running on the CPU engine: the WebGPU adapter \(.+\) is a software fallback$/);
  await expect(page.locator('#engine-info')).toContainText('where the CPU engine is faster; choose WebGPU to use it anyway');
  await openDemo(page, { model: 'bubbly_0101-rk4', size: 32, seed: 7, paused: 1, backend: 'webgpu' });
  await expect(page.locator('#status')).toHaveText(/^Running on the WebGPU engine on .+/);
  await expect(page.locator('#engine-summary')).toHaveText('WebGPU engine');
});
