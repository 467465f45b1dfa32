import { afterAll, beforeAll, expect, it } from 'vitest';
import { seededState } from '../../src/engine/noise.js';
import { EngineConfigError } from '../../src/errors.js';
import { GpuEngine, type GpuEngineOptions } from '../../src/gpu/gpu-engine.js';
import { loadGolden, maxAbs, maxAbsDiff, sameBits, stateAfter } from './helpers/fixtures.js';
import { describeGpu, getGpu, newDevice, releaseGpu, withValidation } from './helpers/gpu.js';
import { randomModel, referenceRun } from './helpers/reference.js';
import { quarterTurn } from './helpers/rotate.js';

// The WebGPU engine's perception angle (docs/method.md, "Rotation and alignment of the
// perception"): the per-cell frame (1/dx, 1/dy, cos, sin) of the field kernel against a
// plain-loop reference (and the CPU engine: gpu-engine.test.ts), angle 0 as the plain kernel bit for bit, the turn's
// direction without any fixture, and setAngle / setSpacing in queue order (both rewrite the
// frame). The golden cases with an angle run in gpu-engine.test.ts. Tolerance 1e-4, as there.
const TOLERANCE = 1e-4;

const golden = loadGolden();
const { model } = golden;
const size = { width: golden.width, height: golden.height, seed: golden.seed };
const cells = golden.width * golden.height;
const angleMap = Float32Array.from({ length: cells }, (_, i) => Math.sin(i * 0.37) * 2);
const gpuHandle = await getGpu();

describeGpu('WebGPU engine: the perception angle (Dawn)', gpuHandle, () => {
  let device: GPUDevice;
  beforeAll(async () => {
    device = await newDevice('nca angle test device');
  });
  afterAll(async () => {
    device?.destroy();
    await releaseGpu();
  });
  const create = (opts: Omit<GpuEngineOptions, 'width' | 'height' | 'device'> = {}, m = model): Promise<GpuEngine> => GpuEngine.create(m, { ...size, device, ...opts });
  const run = (opts: Omit<GpuEngineOptions, 'width' | 'height' | 'device'>, steps: number, between?: (e: GpuEngine) => void): Promise<Float32Array> =>
    withValidation(device, () =>
      stateAfter(async () => {
        const e = await create(opts);
        between?.(e);
        return e;
      }, steps),
    );

  it.each([
    [3, 5, 'heun'],
    [5, 7, 'rk4'],
    [16, 9, 'ssprk3'],
  ] as const)('channels %i, hidden %i, %s: an angle map with dt and spacing maps matches the plain-loop reference', async (channels, hidden, solver) => {
    const m = randomModel(channels, hidden, 0.6 / Math.sqrt(channels));
    const [W, H] = [12, 10];
    const n = W * H;
    const dt = Float32Array.from({ length: n }, (_, i) => 0.25 + (i % 7) * 0.05);
    const dx = Float32Array.from({ length: n }, (_, i) => 0.8 + (i % 5) * 0.1);
    const angle = Float32Array.from({ length: n }, (_, i) => (i % 11) * 0.6 - 3);
    const got = await withValidation(device, () => stateAfter(() => GpuEngine.create(m, { width: W, height: H, seed: 5, solver, dt, dx, dy: 1.25, angle, device }), 3));
    const invDx = dx.map((v) => 1 / v);
    const invDy = new Float32Array(n).fill(1 / 1.25);
    const want = referenceRun(m, 5, H, W, solver, dt, invDx, invDy, 3, angle);
    expect(maxAbsDiff(want, referenceRun(m, 5, H, W, solver, dt, invDx, invDy, 3))).toBeGreaterThan(100 * TOLERANCE);
    expect(maxAbs(want)).toBeLessThan(50);
    expect(maxAbsDiff(got, want)).toBeLessThanOrEqual(TOLERANCE);
  });

  it('angle 0 (the default, a scalar, a map of zeros, or set back from another) is the plain kernel bit for bit', async () => {
    const opts = { solver: 'rk4', dt: 0.5, dx: 1.5 } as const;
    const plain = await run(opts, 2);
    expect(sameBits(await run({ ...opts, angle: 0 }, 2), plain)).toBe(true);
    expect(sameBits(await run({ ...opts, angle: new Float32Array(cells) }, 2), plain)).toBe(true);
    expect(sameBits(await run({ ...opts, angle: angleMap }, 2, (e) => e.setAngle(0)), plain)).toBe(true);
    expect(maxAbsDiff(await run({ ...opts, angle: 0.3 }, 2), plain)).toBeGreaterThan(100 * TOLERANCE);
  });

  it('turns the texture counter-clockwise: pi/2 from a state turned a quarter turn is the plain run turned', async () => {
    const n = 24;
    const opts = { width: n, height: n, seed: 3, solver: 'rk4', dt: 0.5, device } as const;
    const u0 = seededState(3, model.channels, n, n, model.noiseLevel);
    const turned = (angle: number): Promise<Float32Array> =>
      withValidation(device, () =>
        stateAfter(async () => {
          const e = await GpuEngine.create(model, { ...opts, angle });
          await e.writeState(quarterTurn(u0, model.channels, n));
          return e;
        }, 4),
      );
    const want = quarterTurn(await withValidation(device, () => stateAfter(() => GpuEngine.create(model, opts), 4)), model.channels, n);
    expect(maxAbsDiff(want, quarterTurn(u0, model.channels, n))).toBeGreaterThan(100 * TOLERANCE);
    expect(maxAbsDiff(await turned(Math.PI / 2), want)).toBeLessThanOrEqual(TOLERANCE);
    // The opposite turn, and no turn, read the turned state in the wrong frame.
    expect(maxAbsDiff(await turned(-Math.PI / 2), want)).toBeGreaterThan(100 * TOLERANCE);
    expect(maxAbsDiff(await turned(0), want)).toBeGreaterThan(100 * TOLERANCE);
  });

  it('setAngle and setSpacing between queued steps take effect in call order, each keeping the other', async () => {
    const e = await create({ solver: 'euler' });
    const ref = await create({ solver: 'euler' });
    try {
      await withValidation(device, async () => {
        // Queued without awaiting: each step must use the frame set before it was called.
        const queued = [e.step(1)];
        e.setAngle(0.8);
        queued.push(e.step(1));
        e.setSpacing(2, 0.5);
        queued.push(e.step(1));
        e.setAngle(angleMap);
        queued.push(e.step(1));
        await Promise.all(queued);
        await ref.step(1);
        ref.setAngle(0.8);
        await ref.step(1);
        ref.setSpacing(2, 0.5);
        await ref.step(1);
        ref.setAngle(angleMap);
        await ref.step(1);
        expect(sameBits(await e.readState(), await ref.readState())).toBe(true);
      });
      // The same settings given at creation: the frame of a spacing set after an angle still turns.
      const once = await run({ solver: 'euler', angle: 0.8, dx: 2, dy: 0.5 }, 1);
      expect(sameBits(await run({ solver: 'euler', angle: 0.8 }, 1, (x) => x.setSpacing(2, 0.5)), once)).toBe(true);
      expect(sameBits(await run({ solver: 'euler', dx: 2, dy: 0.5 }, 1, (x) => x.setAngle(0.8)), once)).toBe(true);
    } finally {
      e.destroy();
      ref.destroy();
    }
  });

  it('refuses a non-finite angle or a map of the wrong length, at creation and in setAngle', async () => {
    await expect(create({ angle: Number.NaN })).rejects.toThrow(EngineConfigError);
    await expect(create({ angle: new Float32Array(cells - 1) })).rejects.toThrow(/angle: map has 767 values/);
    const e = await create({ angle: 1 });
    try {
      expect(() => e.setAngle(Number.POSITIVE_INFINITY)).toThrow(EngineConfigError);
      expect(() => e.setAngle(Float32Array.from(angleMap).fill(Number.NaN, 3, 4))).toThrow(/angle: map value 3 must be finite/);
      expect(e.angle).toBe(1);
    } finally {
      e.destroy();
    }
  });
});
