import { afterAll, describe, expect, it } from 'vitest';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { seededState } from '../../src/engine/noise.js';
import { DeviceLostError, EngineConfigError, NoAdapterError } from '../../src/errors.js';
import { GpuEngine } from '../../src/gpu/gpu-engine.js';
import { sharedDeviceLeases } from '../../src/host/backend.js';
import { createEngine } from '../../src/host/factory.js';
import { recreateEngine } from '../../src/host/recover.js';
import { loadGolden } from './helpers/fixtures.js';
import { describeGpu, getGpu, newDevice, releaseGpu } from './helpers/gpu.js';

// Recovery after a lost device (src/host/recover.ts, the shared device of src/host/backend.ts), on
// Dawn: a new engine on a fresh device with the same settings, a checkpoint restored, the
// CPU engine when no device can be had, and an in-flight step that fails as a device loss.

const golden = loadGolden();
const loaded = { model: golden.model, onnx: golden.onnx };
const settings = { width: 32, height: 32, seed: 5, solver: 'heun', dt: 0.5 } as const;
const gpuHandle = await getGpu();

afterAll(async () => {
  await releaseGpu();
});

/** A GPU object whose adapter requests find nothing for the first `misses` calls, then Dawn's; counts the calls. */
function flakyGpu(dawn: GPU | undefined, misses: number): { gpu: GPU; calls: () => number } {
  let calls = 0;
  const requestAdapter = async (options?: GPURequestAdapterOptions): Promise<GPUAdapter | null> => {
    calls++;
    if (calls <= misses || !dawn) return null;
    return dawn.requestAdapter(options);
  };
  return { gpu: { requestAdapter, getPreferredCanvasFormat: () => 'rgba8unorm' } as unknown as GPU, calls: () => calls };
}

describe('recreateEngine without a device', () => {
  it("falls back to the CPU engine after the plan's attempts, asking for an adapter on each", async () => {
    const { gpu, calls } = flakyGpu(undefined, Number.POSITIVE_INFINITY);
    const waits: number[] = [];
    const r = await recreateEngine(loaded, { ...settings, gpu }, { gpuAttempts: 3, delaysMs: [0, 5] }, async (ms) => {
      waits.push(ms);
    });
    try {
      expect(r.engine).toBeInstanceOf(CpuEngine);
      expect(r).toMatchObject({ attempts: 3, fellBack: true });
      expect(r.reason).toContain('no new one could be had');
      // A failed probe is not answered from memory: three attempts, three adapter requests.
      expect(calls()).toBe(3);
      expect(waits).toEqual([5, 5]);
      expect(r.engine).toMatchObject({ solver: 'heun', dt: 0.5, steps: 0 });
      expect(Array.from(await r.engine.readState())).toEqual(Array.from(seededState(5, golden.model.channels, 32, 32, golden.model.noiseLevel)));
    } finally {
      r.engine.destroy();
    }
  });

  it('without field.onnx it throws the typed error; a bad option is thrown at once', async () => {
    const { gpu, calls } = flakyGpu(undefined, Number.POSITIVE_INFINITY);
    await expect(recreateEngine({ model: golden.model }, { ...settings, gpu }, { gpuAttempts: 2, delaysMs: [0] })).rejects.toBeInstanceOf(NoAdapterError);
    expect(calls()).toBe(2);
    // Past the loss budget (no attempts) the CPU engine is the only choice.
    await expect(recreateEngine({ model: golden.model }, { ...settings, gpu }, { gpuAttempts: 0, delaysMs: [] })).rejects.toThrow(/not tried again/);
    await expect(recreateEngine(loaded, { ...settings, dt: -1, gpu }, { gpuAttempts: 2, delaysMs: [0] })).rejects.toBeInstanceOf(EngineConfigError);
  });
});

describeGpu('recovery after a device loss (Dawn)', gpuHandle, () => {
  it('a new WebGPU engine on a fresh shared device, same settings; a restored checkpoint continues bit for bit', async () => {
    const dawn = gpuHandle?.gpu;
    if (!dawn) throw new Error('no GPU object');
    const a = (await createEngine(loaded, { ...settings, gpu: dawn, backend: 'webgpu' })) as GpuEngine;
    const reference = await GpuEngine.create(golden.model, { ...settings, device: await newDevice('nca recovery reference') });
    try {
      await a.step(3);
      const checkpoint = await a.readState();
      const lost: string[] = [];
      a.on('devicelost', (e) => lost.push(e.reason));
      a.device.destroy();
      await a.device.lost;
      await Promise.resolve();
      expect(lost).toEqual(['destroyed']);
      expect(() => a.step()).toThrow(DeviceLostError);
      const r = await recreateEngine(loaded, { ...settings, gpu: dawn }, { gpuAttempts: 2, delaysMs: [0] });
      const b = r.engine as GpuEngine;
      try {
        expect(r).toMatchObject({ attempts: 1, fellBack: false });
        expect(b).toBeInstanceOf(GpuEngine);
        expect(b.device).not.toBe(a.device);
        expect(b).toMatchObject({ solver: 'heun', dt: 0.5, steps: 0 });
        expect(Array.from(await b.readState())).toEqual(Array.from(seededState(5, golden.model.channels, 32, 32, golden.model.noiseLevel)));
        await b.writeState(checkpoint);
        await b.step(2);
        await reference.step(5);
        expect(Array.from(await b.readState())).toEqual(Array.from(await reference.readState()));
      } finally {
        b.destroy();
      }
      a.destroy();
      expect(sharedDeviceLeases(dawn)).toBe(0);
    } finally {
      reference.destroy();
      reference.device.destroy();
    }
  });

  it('a device that is back on the second attempt: WebGPU again', async () => {
    const dawn = gpuHandle?.gpu;
    const { gpu, calls } = flakyGpu(dawn, 1);
    const r = await recreateEngine(loaded, { ...settings, gpu }, { gpuAttempts: 3, delaysMs: [0] });
    try {
      expect(r).toMatchObject({ attempts: 2, fellBack: false });
      expect(r.engine).toBeInstanceOf(GpuEngine);
      expect(calls()).toBe(2);
      await r.engine.step(1);
    } finally {
      r.engine.destroy();
    }
  });

  it('a step in flight when the device goes fails with DeviceLostError, as every later call does', async () => {
    const device = await newDevice('nca in-flight loss device');
    const e = await GpuEngine.create(golden.model, { ...settings, device });
    try {
      const events: string[] = [];
      e.on('devicelost', (ev) => events.push(ev.reason));
      const inFlight = e.step(20);
      device.destroy();
      await expect(inFlight).rejects.toBeInstanceOf(DeviceLostError);
      expect(events).toEqual(['destroyed']);
      expect(() => e.readState()).toThrow(DeviceLostError);
    } finally {
      e.destroy();
    }
  });
});
