import { expect, test } from '@playwright/test';
import { autocorrelation, captureErrors, demoPixels, waitStopped } from './helpers.js';

// The page as the README's demo command serves it: the bundled models of
// public/models/manifest.json, written by scripts/train-bundled.sh.

interface Entry {
  id: string;
  path: string;
  group: string;
  texture: string;
  solver: string;
  iterations: number;
  thumbnail: string;
}

test('the default page opens on a bundled model, fetches only its files and grows its texture', async ({ page }) => {
  const errors = captureErrors(page);
  const fetched: string[] = [];
  page.on('request', (r) => {
    const path = new URL(r.url()).pathname;
    if (/\/(model\.json|field\.onnx)$/.test(path)) fetched.push(path);
  });
  await page.goto('/?size=64&seed=1&stop=60');
  await expect(page.locator('body')).toHaveAttribute('data-ready', '1', { timeout: 60_000 });
  const manifest = (await (await page.request.get('/models/manifest.json')).json()) as { models: Entry[] };
  // One card per texture, a row per group (texture, size, noise level), one button per model.
  await expect(page.locator('.model-group')).toHaveCount(new Set(manifest.models.map((m) => m.texture)).size);
  await expect(page.locator('.model-group .solvers')).toHaveCount(new Set(manifest.models.map((m) => m.group)).size);
  await expect(page.locator('.model')).toHaveCount(manifest.models.length);
  const first = manifest.models[0];
  await expect(page.locator('.model[aria-selected="true"]')).toHaveAttribute('data-id', first?.id ?? '');
  // The other models load only when picked.
  expect(fetched).toEqual([`/models/${first?.path}`, `/models/${first?.path.replace('model.json', 'field.onnx')}`]);
  await waitStopped(page, 60);
  expect(autocorrelation(await demoPixels(page))).toBeGreaterThan(0.4);
  expect(errors).toEqual([]);
});

test('every bundled model was trained at 128 px (the zoo: the size its id names) for at least 1000 iterations and ships its files', async ({ page }) => {
  const manifest = (await (await page.request.get('/models/manifest.json')).json()) as { models: Entry[] };
  expect(manifest.models.length).toBeGreaterThan(0);
  for (const m of manifest.models) {
    const model = (await (await page.request.get(`/models/${m.path}`)).json()) as {
      noise_level: number;
      training: { image_size: number; iterations: number; solver: string; final_loss: number };
    };
    const zooSize = /-(\d+)px$/.exec(m.id)?.[1];
    if (zooSize !== undefined) {
      // The zoo (scripts/train-zoo.sh): <texture>-<solver>-<size>px, the seed paper's noise level.
      expect(model.training.image_size, m.id).toBe(Number(zooSize));
      expect(model.noise_level, m.id).toBe(0.15);
      expect(m.id, m.id).toContain(`-${m.solver}-`);
    } else {
      expect(model.training.image_size, m.id).toBe(128);
    }
    expect(model.training.iterations, m.id).toBeGreaterThanOrEqual(1000);
    expect(model.training.solver, m.id).toBe(m.solver);
    expect(Number.isFinite(model.training.final_loss), m.id).toBe(true);
    for (const file of [m.thumbnail, m.path.replace('model.json', 'field.onnx')]) {
      const r = await page.request.get(`/models/${file}`);
      expect(r.status(), file).toBe(200);
    }
  }
});

test('the bundled set: at least 3 textures trained with RK4, and an Euler-trained counterpart of one', async ({ page }) => {
  const manifest = (await (await page.request.get('/models/manifest.json')).json()) as { models: (Entry & { texture: string })[] };
  const rk4Textures = new Set(manifest.models.filter((m) => m.solver === 'rk4').map((m) => m.texture));
  expect(rk4Textures.size).toBeGreaterThanOrEqual(3);
  const eulerTwins = manifest.models.filter((m) => m.solver === 'euler' && rk4Textures.has(m.texture));
  expect(eulerTwins.length).toBeGreaterThanOrEqual(1);
});
