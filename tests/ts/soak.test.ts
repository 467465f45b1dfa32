import { afterAll, describe, expect, it } from 'vitest';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { liveOrtSessions } from '../../src/cpu/ort-field.js';
import { GpuEngine } from '../../src/gpu/gpu-engine.js';
import { countBuffers } from './helpers/buffer-count.js';
import { loadGolden } from './helpers/fixtures.js';
import { describeGpu, getGpu, newDevice, releaseGpu } from './helpers/gpu.js';

// Soak: each engine created, stepped, read and destroyed CYCLES times (default 500;
// NCA_SOAK_CYCLES to change). The counts that must come back exactly are asserted: the
// device's live buffers (counted on the device itself) and onnxruntime-web's open sessions.
// Memory is only printed (process RSS and JS heap at the start, the middle and the end),
// since the allocator keeps what it freed; the figures go to the notes, not into assertions.
// What is asserted instead is exact: a destroyed engine is garbage (a WeakRef to it is cleared
// by a full collection).

const CYCLES = Number(process.env['NCA_SOAK_CYCLES'] ?? 500);
const golden = loadGolden();
const grid = { width: 16, height: 16, seed: 1 } as const;
const gpuHandle = await getGpu();

afterAll(async () => {
  await releaseGpu();
});

const mib = (bytes: number): string => (bytes / 2 ** 20).toFixed(1);

/** Runs `cycle` CYCLES times; prints RSS and heap at the start, middle and end; returns the counts seen at the middle. */
async function soak(name: string, cycle: (i: number) => Promise<void>, count: () => number): Promise<number[]> {
  const marks: string[] = [];
  const counts: number[] = [];
  const mark = (at: string): void => {
    // With node --expose-gc the figures are after a collection; without it they include garbage not yet collected.
    (globalThis as { gc?: () => void }).gc?.();
    const m = process.memoryUsage();
    marks.push(`${at}: rss ${mib(m.rss)} MiB, heap ${mib(m.heapUsed)} MiB${'gc' in globalThis ? ' (after gc)' : ''}`);
    counts.push(count());
  };
  const t0 = performance.now();
  mark('start');
  for (let i = 0; i < CYCLES; i++) {
    await cycle(i);
    if (i + 1 === Math.floor(CYCLES / 2)) mark(`after ${i + 1}`);
  }
  mark(`after ${CYCLES}`);
  console.log(`soak ${name}, ${CYCLES} cycles in ${((performance.now() - t0) / 1000).toFixed(1)} s: ${marks.join('; ')}`);
  return counts;
}

describe('soak: the CPU engine', () => {
  it(`created, stepped, read and destroyed ${CYCLES} times leaves no onnxruntime session open`, async () => {
    const before = liveOrtSessions();
    const counts = await soak(
      'CPU engine',
      async (i) => {
        const e = await CpuEngine.create(golden.model, golden.onnx, { ...grid, solver: i % 2 ? 'rk4' : 'heun' });
        await e.step(2);
        await e.readState();
        e.destroy();
        // Its session is released once the queued work is done.
        await new Promise((r) => setTimeout(r, 0));
      },
      liveOrtSessions,
    );
    await new Promise((r) => setTimeout(r, 50));
    expect(counts.every((c) => c <= before + 1)).toBe(true);
    expect(liveOrtSessions()).toBe(before);
  }, 900_000);
});

describeGpu('soak: the WebGPU engine (Dawn)', gpuHandle, () => {
  it(`created, stepped, read and destroyed ${CYCLES} times on one device leaves no buffer alive`, async () => {
    const device = await newDevice('nca soak device');
    const counted = countBuffers(device);
    try {
      const counts = await soak(
        'WebGPU engine',
        async (i) => {
          const e = await GpuEngine.create(golden.model, { ...grid, device, solver: i % 2 ? 'rk4' : 'heun' });
          await e.step(2);
          await e.readState();
          e.destroy();
        },
        counted.live,
      );
      expect(counts).toEqual([0, 0, 0]);
      expect(counted.created()).toBeGreaterThan(CYCLES * 10);
    } finally {
      device.destroy();
    }
  }, 900_000);
});

/** Whether `make`'s object becomes garbage once the caller drops it (after a few full collections). */
async function collectable(make: () => Promise<object>): Promise<boolean> {
  const gc = (globalThis as { gc?: () => void }).gc;
  if (!gc) throw new Error('no global.gc: run node with --expose-gc (vitest.config.ts does)');
  const ref = new WeakRef(await make());
  for (let i = 0; i < 10 && ref.deref() !== undefined; i++) {
    await new Promise((r) => setTimeout(r, 10));
    gc();
  }
  return ref.deref() === undefined;
}

describe('a destroyed engine is garbage', () => {
  it('the CPU engine', async () => {
    const made = collectable(async () => {
      const e = await CpuEngine.create(golden.model, golden.onnx, grid);
      await e.step(1);
      e.destroy();
      return e;
    });
    expect(await made).toBe(true);
  });
});

describeGpu('a destroyed WebGPU engine is garbage (Dawn)', gpuHandle, () => {
  it('on a device that lives on: nothing the device keeps (device.lost, its listeners) holds the engine', async () => {
    const device = await newDevice('nca collectable engine device');
    try {
      const made = collectable(async () => {
        const e = await GpuEngine.create(golden.model, { ...grid, device });
        await e.step(1);
        await e.readState();
        e.destroy();
        return e;
      });
      expect(await made).toBe(true);
    } finally {
      device.destroy();
    }
  });
});
