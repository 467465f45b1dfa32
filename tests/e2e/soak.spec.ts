import { expect, type Page, test } from '@playwright/test';
import { addWidgets, captureErrors, MODEL_URL, openDemo } from './helpers.js';

// Soak in the browser: the demo's model switched 200 times, and a page of 16 running widgets
// added and removed ten times. What must come back exactly is asserted: the page's live GPU
// buffers (every GPUDevice.createBuffer counted, minus every destroy). The JS heap is printed
// for the notes, not asserted.

/** Counts the page's live GPU buffers from before any script runs. */
async function countGpuBuffers(page: Page): Promise<void> {
  await page.addInitScript(() => {
    const w = window as unknown as { liveGpuBuffers: number };
    w.liveGpuBuffers = 0;
    const proto = (globalThis as { GPUDevice?: { prototype: GPUDevice } }).GPUDevice?.prototype;
    if (!proto) return;
    const create = proto.createBuffer;
    proto.createBuffer = function (this: GPUDevice, desc: GPUBufferDescriptor): GPUBuffer {
      const buffer = create.call(this, desc);
      w.liveGpuBuffers++;
      let destroyed = false;
      const destroy = buffer.destroy.bind(buffer);
      buffer.destroy = (): undefined => {
        if (!destroyed) w.liveGpuBuffers--;
        destroyed = true;
        return destroy();
      };
      return buffer;
    };
  });
}

const liveBuffers = (page: Page): Promise<number> => page.evaluate(() => (window as unknown as { liveGpuBuffers: number }).liveGpuBuffers);
const heapMiB = (page: Page): Promise<string> =>
  page.evaluate(() => {
    const m = (performance as Performance & { memory?: { usedJSHeapSize: number } }).memory;
    return m ? (m.usedJSHeapSize / 2 ** 20).toFixed(1) : 'n/a';
  });

test('demo: the model switched 200 times on WebGPU leaves the buffers of one model, no more', async ({ page }) => {
  test.setTimeout(600_000);
  const errors = captureErrors(page);
  await countGpuBuffers(page);
  await openDemo(page, { model: 'bubbly_0101-euler', backend: 'webgpu', size: 32, seed: 1 });
  await expect(page.locator('#engine-info')).toHaveAttribute('data-backend', 'webgpu');
  const idle = (): Promise<void> => page.evaluate(() => (window as unknown as { ncaDemo: { idle(): Promise<void> } }).ncaDemo.idle());
  await idle();
  const oneModel = await liveBuffers(page);
  expect(oneModel).toBeGreaterThan(0);
  const heap: string[] = [`start ${await heapMiB(page)}`];
  const models = ['bubbly_0101-rk4', 'bubbly_0101-euler'];
  for (let i = 0; i < 200; i++) {
    await page.locator(`.model[data-id="${models[i % 2]}"]`).click();
    await idle();
    if (i === 99) heap.push(`after 100 ${await heapMiB(page)}`);
  }
  await expect(page.locator('body')).toHaveAttribute('data-backend', 'webgpu');
  heap.push(`after 200 ${await heapMiB(page)}`);
  console.log(`demo soak, JS heap MiB: ${heap.join('; ')}; live GPU buffers ${await liveBuffers(page)} (one model: ${oneModel})`);
  expect(await liveBuffers(page)).toBe(oneModel);
  expect(errors).toEqual([]);
});

test('16 running widgets added and removed 10 times on one page: every GPU buffer is freed each time', async ({ page }) => {
  test.setTimeout(600_000);
  const errors = captureErrors(page);
  await countGpuBuffers(page);
  const sixteen = Array.from({ length: 16 }, (_, i) => ({ src: MODEL_URL, size: '16', backend: 'webgpu', seed: String(i), 'steps-per-frame': '2' }));
  const heap: string[] = [];
  await addWidgets(page, sixteen);
  for (let round = 0; round < 10; round++) {
    // The same page throughout: round 1's widgets come from addWidgets, later ones are added again in place.
    if (round > 0) {
      await page.evaluate((list) => {
        for (const [i, a] of list.entries()) {
          const el = document.createElement('noise-nca');
          el.id = `w${i}`;
          for (const [k, v] of Object.entries(a)) el.setAttribute(k, v);
          document.body.append(el);
        }
      }, sixteen);
    }
    for (let i = 0; i < 16; i++) await expect(page.locator(`#w${i}`)).toHaveAttribute('state', 'running', { timeout: 60_000 });
    await expect.poll(async () => page.locator('#w15').evaluate((el) => (el as HTMLElement & { steps: number }).steps), { timeout: 30_000 }).toBeGreaterThan(2);
    expect(await liveBuffers(page)).toBeGreaterThan(0);
    await page.evaluate(() => {
      for (const el of document.querySelectorAll('noise-nca')) el.remove();
    });
    await expect.poll(() => liveBuffers(page), { timeout: 10_000 }).toBe(0);
    if (round === 0 || round === 4 || round === 9) heap.push(`round ${round + 1} ${await heapMiB(page)}`);
  }
  console.log(`widget soak, JS heap MiB after removing 16 widgets: ${heap.join('; ')}`);
  expect(errors).toEqual([]);
});
