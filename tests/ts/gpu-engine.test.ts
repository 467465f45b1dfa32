import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { stateToRgba } from '../../src/engine/render-rgba.js';
import { EngineDestroyedError } from '../../src/errors.js';
import { GpuEngine } from '../../src/gpu/gpu-engine.js';
import { GOLDEN_FOLDERS, loadGolden, maxAbsDiff, sameBits, stateAfter } from './helpers/fixtures.js';
import { describeGpu, type GpuHandle, getGpu, newDevice, releaseGpu, withValidation } from './helpers/gpu.js';

// The WGSL engine on Dawn (software Vulkan) against the PyTorch golden fixtures and the
// CPU engine. Tolerance 1e-4 max abs error, the same as the CPU engine's: the kernels
// are float32 like PyTorch and differ only in summation order and FMA contraction.
const TOLERANCE = 1e-4;

const golden = loadGolden();
const size = { width: golden.width, height: golden.height, seed: golden.seed };
const gpuHandle: GpuHandle | null = await getGpu();

describeGpu('WebGPU engine (Dawn)', gpuHandle, () => {
  let device: GPUDevice;
  let engine: GpuEngine;

  beforeAll(async () => {
    if (!gpuHandle) return;
    device = await newDevice('nca test device');
    engine = await GpuEngine.create(golden.model, { ...size, device });
  });

  afterAll(async () => {
    engine?.destroy();
    device?.destroy();
    await releaseGpu();
  });

  it('seeds the fixture initial state bit for bit', async () => {
    const state = await withValidation(device, () => engine.readState());
    expect(sameBits(state, golden.initial)).toBe(true);
  });

  // One engine per golden set: the Laplacian split is a model fact compiled into the kernel.
  describe.each(GOLDEN_FOLDERS)('golden fixtures (%s)', (folder) => {
    const set = loadGolden(folder);
    let e: GpuEngine;
    beforeAll(async () => {
      e = await GpuEngine.create(set.model, { ...size, device });
    });
    afterAll(() => e?.destroy());

    it.each(set.cases.map((c) => [c.title, c] as const))('%s', async (_title, c) => {
      const state = await withValidation(device, async () => {
        await e.reset(set.seed);
        e.setSolver(c.solver);
        e.setDt(c.dt);
        e.setSpacing(c.dx, c.dy);
        e.setAngle(c.angle);
        await e.step(c.steps);
        return e.readState();
      });
      expect(maxAbsDiff(state, c.state)).toBeLessThanOrEqual(TOLERANCE);
    });
  });

  // The second case turns the perception by a polar-like angle map plus a constant (docs/method.md).
  const [W, H] = [64, 48];
  const angleMap = Float32Array.from({ length: W * H }, (_, i) => Math.atan2((i % W) - W / 2 + 0.5, Math.floor(i / W) - H / 2 + 0.5) + 0.25);
  it.each([
    ['', undefined],
    [' with an angle map', angleMap],
  ])('matches the CPU engine step for step on a 64 x 48 grid (rk4, dt 0.5)%s', async (_label, angle) => {
    const opts = { width: W, height: H, seed: 11, solver: 'rk4', dt: 0.5, ...(angle ? { angle } : {}) } as const;
    const cpu = await CpuEngine.create(golden.model, golden.onnx, opts);
    const gpu = await GpuEngine.create(golden.model, { ...opts, device });
    try {
      await withValidation(device, async () => {
        for (let i = 0; i < 3; i++) {
          await Promise.all([cpu.step(2), gpu.step(2)]);
          expect(maxAbsDiff(await gpu.readState(), await cpu.readState())).toBeLessThanOrEqual(TOLERANCE);
        }
      });
    } finally {
      cpu.destroy();
      gpu.destroy();
    }
  });

  it('renders RGB and a hidden channel like the CPU conversion (within 1/255)', async () => {
    const texture = device.createTexture({
      label: 'nca test render target',
      size: [golden.width, golden.height],
      format: 'rgba8unorm',
      usage: GPUTextureUsage.RENDER_ATTACHMENT | GPUTextureUsage.COPY_SRC,
    });
    const bytesPerRow = Math.ceil((golden.width * 4) / 256) * 256;
    const readback = device.createBuffer({ label: 'nca test render readback', size: bytesPerRow * golden.height, usage: GPUBufferUsage.COPY_DST | GPUBufferUsage.MAP_READ });
    try {
      await engine.reset(golden.seed);
      engine.setSolver('heun');
      engine.setDt(1);
      engine.setSpacing(1, 1);
      await engine.step(2);
      const state = await engine.readState();
      for (const view of [{ kind: 'rgb' } as const, { kind: 'channel', channel: 7 } as const]) {
        const pixels = await withValidation(device, async () => {
          engine.renderTo(texture, view);
          const enc = device.createCommandEncoder({ label: 'nca test copy' });
          enc.copyTextureToBuffer({ texture }, { buffer: readback, bytesPerRow }, [golden.width, golden.height]);
          device.queue.submit([enc.finish()]);
          await readback.mapAsync(GPUMapMode.READ);
          const rows = new Uint8Array(readback.getMappedRange().slice(0));
          readback.unmap();
          const out = new Uint8Array(golden.width * golden.height * 4);
          for (let y = 0; y < golden.height; y++) out.set(rows.subarray(y * bytesPerRow, y * bytesPerRow + golden.width * 4), y * golden.width * 4);
          return out;
        });
        const expected = stateToRgba(state, golden.model.channels, golden.height, golden.width, view);
        let worst = 0;
        for (let i = 0; i < expected.length; i++) worst = Math.max(worst, Math.abs((pixels[i] ?? 0) - (expected[i] ?? 0)));
        expect(worst).toBeLessThanOrEqual(1);
      }
    } finally {
      texture.destroy();
      readback.destroy();
    }
  });

  it('reports divergence (overflow and non-finite) as an event, once per reset', async () => {
    const e = await GpuEngine.create(golden.model, { ...size, device, divergenceBound: 0.1 });
    try {
      const events: string[] = [];
      e.on('diverged', (ev) => events.push(`${ev.reason}@${ev.step}`));
      await withValidation(device, async () => {
        await e.step(1);
        await e.step(1);
        await e.reset();
        await e.step(1);
      });
      expect(events).toEqual(['overflow@1', 'overflow@1']);
      // A huge dt blows the state up to infinity, then NaN.
      const quiet: string[] = [];
      const f = await GpuEngine.create(golden.model, { ...size, device, dt: 1e30 });
      f.on('diverged', (ev) => quiet.push(ev.reason));
      try {
        await f.step(4);
      } finally {
        f.destroy();
      }
      expect(quiet).toEqual(['nonfinite']);
    } finally {
      e.destroy();
    }
  });

  it('is bit-identical across repeated runs', async () => {
    const run = (): Promise<Float32Array> => stateAfter(() => GpuEngine.create(golden.model, { ...size, device, solver: 'ssprk3', dt: 0.5 }), 3);
    const a = await run();
    const b = await run();
    expect(sameBits(a, b)).toBe(true);
  });

  it('leaves a device it did not create alive, and refuses use after destroy', async () => {
    const e = await GpuEngine.create(golden.model, { ...size, device });
    e.destroy();
    e.destroy();
    expect(() => e.step()).toThrow(EngineDestroyedError);
    expect(() => e.readState()).toThrow(EngineDestroyedError);
    // The shared device still works.
    await withValidation(device, () => engine.readState());
  });
});
