import { expect, type Page, test } from '@playwright/test';
import { addWidgets, captureErrors, MODEL_URL, openDemo } from './helpers.js';
import type { SoakReport } from './pages/engine-soak.js';

// Soak in the browser: the demo's model switched 200 times, a page of 16 running widgets added
// and removed ten times, 16 widgets through ten minutes of page time, and each engine created
// and destroyed 500 times. What must come back exactly is asserted: the page's live GPU
// buffers (every GPUDevice.createBuffer counted, minus every destroy). The JS heap is printed
// for the notes, not asserted.

// The label of a state read-back's staging buffer (src/gpu/gpu-backend.ts, readPacked): it lives
// only while its read-back maps, so a count taken mid-read-back holds one per read-back in flight.
const READ_STAGING = 'nca readState staging';

/**
 * Counts the page's live GPU buffers, apart those of read-backs in flight, and the read-backs
 * ever made, and keeps a way to its JS heap, from before any script runs.
 */
async function countGpuBuffers(page: Page): Promise<void> {
  await page.addInitScript((staging: string) => {
    const w = window as unknown as { liveGpuBuffers: number; liveStaging: number; readBackBuffers: number; heapBytes: () => number | undefined };
    w.liveGpuBuffers = 0;
    w.liveStaging = 0;
    w.readBackBuffers = 0;
    // The page's own performance object: a fake clock replaces window.performance, which has no heap figure.
    const perf = performance as Performance & { memory?: { usedJSHeapSize: number } };
    w.heapBytes = () => perf.memory?.usedJSHeapSize;
    const proto = (globalThis as { GPUDevice?: { prototype: GPUDevice } }).GPUDevice?.prototype;
    if (!proto) return;
    const create = proto.createBuffer;
    proto.createBuffer = function (this: GPUDevice, desc: GPUBufferDescriptor): GPUBuffer {
      const buffer = create.call(this, desc);
      const isStaging = desc.label === staging;
      w.liveGpuBuffers++;
      if (isStaging) {
        w.liveStaging++;
        w.readBackBuffers++;
      }
      let destroyed = false;
      const destroy = buffer.destroy.bind(buffer);
      buffer.destroy = (): undefined => {
        if (!destroyed) {
          w.liveGpuBuffers--;
          if (isStaging) w.liveStaging--;
        }
        destroyed = true;
        return destroy();
      };
      return buffer;
    };
  }, READ_STAGING);
}

const liveBuffers = (page: Page): Promise<number> => page.evaluate(() => (window as unknown as { liveGpuBuffers: number }).liveGpuBuffers);
/** Live buffers but those of read-backs in flight, and those of read-backs in flight. */
const liveSplit = (page: Page): Promise<{ own: number; staging: number }> =>
  page.evaluate(() => {
    const w = window as unknown as { liveGpuBuffers: number; liveStaging: number };
    return { own: w.liveGpuBuffers - w.liveStaging, staging: w.liveStaging };
  });
const readBacks = (page: Page): Promise<number> => page.evaluate(() => (window as unknown as { readBackBuffers: number }).readBackBuffers);
const heapMiB = (page: Page): Promise<string> =>
  page.evaluate(() => {
    const bytes = (window as unknown as { heapBytes: () => number | undefined }).heapBytes();
    return bytes === undefined ? 'n/a' : (bytes / 2 ** 20).toFixed(1);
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

// Ten minutes in the life of a page of 16 widgets, on Playwright's fake clock: it runs a second
// at a time, with a short real pause after each so that the GPU work of the frames it started
// can finish (SwiftShader steps in real time, and the loop never starts a frame while one is in
// flight). So every timer fires as in ten minutes (the frame loop, the read-back every 3 s of
// stepping, its idle timer), while the steps are what this machine manages meanwhile.
test('16 widgets through ten minutes of page time (a fake clock): the live GPU buffers stay those of 16 engines', async ({ page }) => {
  test.setTimeout(600_000);
  const errors = captureErrors(page);
  await countGpuBuffers(page);
  await page.clock.install();
  const attrs = { src: MODEL_URL, size: '32', backend: 'webgpu', 'steps-per-frame': '4' };
  await addWidgets(
    page,
    Array.from({ length: 16 }, (_, i) => ({ ...attrs, seed: String(i) })),
  );
  for (let i = 0; i < 16; i++) await expect(page.locator(`#w${i}`)).toHaveAttribute('state', 'running', { timeout: 60_000 });
  const steps = (): Promise<number[]> => page.evaluate(() => [...document.querySelectorAll('noise-nca')].map((el) => (el as HTMLElement & { steps: number }).steps));
  const second = async (): Promise<void> => {
    await page.clock.runFor(1000);
    await page.waitForTimeout(50);
  };
  await expect
    .poll(
      async () => {
        await second();
        return Math.min(...(await steps()));
      },
      { timeout: 120_000 },
    )
    .toBeGreaterThan(0);
  const { own: engines } = await liveSplit(page);
  const firstSteps = await steps();
  const readBacksBefore = await readBacks(page);
  const report: string[] = [`start: ${engines} buffers, heap ${await heapMiB(page)} MiB`];
  const started = Date.now();
  for (let s = 1; s <= 600; s++) {
    await second();
    if (s % 300 === 0) {
      // The engines' own buffers exactly; besides them at most one read-back in flight per widget.
      const live = await liveSplit(page);
      expect(live.own).toBe(engines);
      expect(live.staging).toBeLessThanOrEqual(16);
      const now = await steps();
      report.push(
        `${s / 60} min (${((Date.now() - started) / 1000).toFixed(0)} s real): ${live.own} buffers (+${live.staging} read-backs in flight), heap ${await heapMiB(page)} MiB, steps ${Math.min(...now)}-${Math.max(...now)}, read-backs ${(await readBacks(page)) - readBacksBefore}`,
      );
    }
  }
  const last = await steps();
  expect(last.every((n, i) => n > (firstSteps[i] ?? n))).toBe(true);
  expect(await readBacks(page)).toBeGreaterThan(readBacksBefore + 16);
  for (let i = 0; i < 16; i++) await expect(page.locator(`#w${i}`)).toHaveAttribute('state', 'running');
  console.log(`16 widgets, ten minutes of page time: ${report.join('; ')}`);
  expect(errors).toEqual([]);
});

// Each engine created, stepped, read and destroyed in a page, as tests/ts/soak.test.ts does in
// Node (NCA_SOAK_CYCLES, default 500).
const CYCLES = Number(process.env['NCA_SOAK_CYCLES'] ?? 500);

for (const backend of ['cpu', 'webgpu'] as const) {
  test(`the ${backend} engine created, stepped, read and destroyed ${CYCLES} times in a page leaves nothing alive`, async ({ page }) => {
    test.setTimeout(900_000);
    const errors = captureErrors(page);
    await page.goto('/tests/e2e/pages/engine-soak.html');
    await page.waitForFunction(() => (window as unknown as { engineSoakReady?: boolean }).engineSoakReady === true);
    const report = await page.evaluate(
      ([b, url, n]) => (window as unknown as { engineSoak: Record<string, (u: string, c: number) => Promise<SoakReport>> }).engineSoak[b]?.(url, n),
      [backend, MODEL_URL, CYCLES] as const,
    );
    if (!report) throw new Error(`no ${backend} soak on the page`);
    console.log(
      `${backend} engine soak in Chromium, ${CYCLES} cycles in ${report.seconds.toFixed(1)} s: live ${backend === 'cpu' ? 'sessions' : 'buffers'} ${report.counts.join(' / ')}, JS heap MiB after gc ${report.heapMiB.join(' / ')} (start / middle / end)`,
    );
    // The CPU engine's session of the cycle in flight may still be open at the middle mark.
    const [start = -1, middle, end] = report.counts;
    if (backend === 'cpu') expect(middle).toBeLessThanOrEqual(start + 1);
    else expect(middle).toBe(0);
    expect(end).toBe(start);
    if (backend === 'webgpu') expect(report.created).toBeGreaterThan(CYCLES * 10);
    expect(report.collected, 'a destroyed engine is garbage').toBe(true);
    expect(errors).toEqual([]);
  });
}
