import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { liveOrtSessions } from '../../src/cpu/ort-field.js';
import type { EngineOptions, NcaEngine } from '../../src/engine/engine.js';
import { EngineConfigError, OnnxMissingError } from '../../src/errors.js';
import { GpuEngine } from '../../src/gpu/gpu-engine.js';
import { loadBlendGolden } from './helpers/blend-golden.js';
import { maxAbsDiff, sameBits, stateAfter } from './helpers/fixtures.js';
import { describeGpu, getGpu, newDevice, releaseGpu, withValidation } from './helpers/gpu.js';
import { randomModel } from './helpers/reference.js';

// Blending two models in the field, (1 - a) f1 + a f2 (docs/method.md, "Blending two models"),
// on both engines against PyTorch (tests/fixtures/golden-blend/: a partner of another hidden
// width, a scalar amount, the partner alone, a brush-like disc map and a ramp map at dx 1.5),
// and the engine API around it: amount 0 is the model alone bit for bit, a blend set later is
// the same as one given at creation, setBlend(null) goes back, bad partners and amounts are
// refused by name, and replaced partners free what they held. Tolerance 1e-4, as for every
// golden case.
const TOLERANCE = 1e-4;

const golden = loadBlendGolden();
const { first, second } = golden;
const size = { width: golden.width, height: golden.height, seed: golden.seed };
type Create = (options?: Omit<EngineOptions, 'width' | 'height'>) => Promise<NcaEngine>;

function blendSuite(name: string, create: () => Create, wrap: <T>(body: () => Promise<T>) => Promise<T>): void {
  const after = (options: Omit<EngineOptions, 'width' | 'height'>, steps: number): Promise<Float32Array> => wrap(() => stateAfter(() => create()(options), steps));

  it.each(golden.cases.map((c) => [c.title, c] as const))('%s matches PyTorch', async (_t, c) => {
    const got = await after({ solver: c.solver, dt: c.dt, dx: c.dx, dy: c.dy, blend: { model: second, amount: c.amount } }, c.steps);
    const alone = await after({ solver: c.solver, dt: c.dt, dx: c.dx, dy: c.dy }, c.steps);
    console.info(`${name} blend ${c.title}: max abs diff ${maxAbsDiff(got, c.state).toExponential(2)} (the model alone: ${maxAbsDiff(alone, c.state).toFixed(3)})`);
    expect(maxAbsDiff(got, c.state)).toBeLessThanOrEqual(TOLERANCE);
    // The fixture tells the blend from the model alone by far more than the tolerance.
    expect(maxAbsDiff(alone, c.state)).toBeGreaterThan(1000 * TOLERANCE);
  });

  it('one Euler step at dt 1 adds the blended field at a = 0.5', async () => {
    const got = await after({ solver: 'euler', dt: 1, blend: { model: second, amount: 0.5 } }, 1);
    expect(
      maxAbsDiff(
        got.map((v, i) => v - (golden.initial[i] as number)),
        golden.fieldHalf,
      ),
    ).toBeLessThanOrEqual(TOLERANCE);
  });

  it('amount 0 is the model alone bit for bit; a blend set later equals one given at creation; null goes back', async () => {
    const c = golden.cases[2];
    if (!c) throw new Error('golden-blend has fewer than 3 cases');
    const settings = { solver: c.solver, dt: c.dt };
    const alone = await after(settings, 4);
    expect(sameBits(await after({ ...settings, blend: { model: second, amount: 0 } }, 4), alone)).toBe(true);
    const atCreation = await after({ ...settings, blend: { model: second, amount: c.amount } }, 4);
    const e = await create()(settings);
    try {
      expect(e.blend).toBeNull();
      e.setBlendAmount(c.amount);
      await e.setBlend({ model: second });
      expect(e.blend?.model.name).toBe(second.model.name);
      await e.step(4);
      expect(sameBits(await e.readState(), atCreation)).toBe(true);
      await e.setBlend(null);
      await e.reset();
      expect(e.blend).toBeNull();
      await e.step(4);
      expect(sameBits(await e.readState(), alone)).toBe(true);
    } finally {
      e.destroy();
    }
  });

  it('refuses another channel count, amounts outside [0, 1] and maps of the wrong size, by name', async () => {
    const e = await create()();
    try {
      const eight = { model: { model: randomModel(8, 16) } };
      expect(() => e.setBlend(eight)).toThrow(EngineConfigError);
      expect(() => e.setBlend(eight)).toThrow(/partner model .* has 8 channels; this engine's model has 12/);
      for (const bad of [-0.01, 1.5, Number.NaN]) expect(() => e.setBlendAmount(bad)).toThrow(/blend amount: must be a number in \[0, 1\]/);
      expect(() => e.setBlendAmount(new Float32Array(5))).toThrow(/map has 5 values, expected width \* height = 768/);
      const map = new Float32Array(golden.width * golden.height).fill(0.5);
      map[17] = 2;
      expect(() => e.setBlend({ model: second, amount: map })).toThrow(/map value 17 must be in \[0, 1\], got 2/);
      expect(() => e.setBlend({ model: randomModel(12, 16) } as never)).toThrow(/must be a loaded model, what loadModel returns/);
      // Nothing refused reached the engine.
      expect(e.blend).toBeNull();
      await e.step(1);
    } finally {
      e.destroy();
    }
  });
}

describe('CPU engine: blending two models', () => {
  blendSuite(
    'CPU',
    () =>
      (options = {}) =>
        CpuEngine.create(first.model, first.onnx, { ...size, ...options }),
    (body) => body(),
  );

  it('a partner without field.onnx is an OnnxMissingError; replaced and removed partners release their sessions', async () => {
    const before = liveOrtSessions();
    const e = await CpuEngine.create(first.model, first.onnx, size);
    try {
      expect(() => e.setBlend({ model: { model: second.model } })).toThrow(OnnxMissingError);
      await e.setBlend({ model: second });
      expect(liveOrtSessions()).toBe(before + 2);
      await e.setBlend({ model: second, amount: 1 });
      expect(liveOrtSessions()).toBe(before + 2);
      await e.setBlend(null);
      expect(liveOrtSessions()).toBe(before + 1);
      await e.setBlend({ model: second });
    } finally {
      e.destroy();
    }
    await new Promise((resolve) => setTimeout(resolve, 50));
    expect(liveOrtSessions()).toBe(before);
  });
});

const gpuHandle = await getGpu();

describeGpu('WebGPU engine: blending two models (Dawn)', gpuHandle, () => {
  let device: GPUDevice;
  beforeAll(async () => {
    device = await newDevice('nca blend test device');
  });
  afterAll(async () => {
    device?.destroy();
    await releaseGpu();
  });
  blendSuite(
    'WebGPU',
    () =>
      (options = {}) =>
        GpuEngine.create(first.model, { ...size, device, ...options }),
    (body) => withValidation(device, body),
  );

  it('a replaced or removed partner frees its buffers', async () => {
    const e = await GpuEngine.create(first.model, { ...size, device });
    try {
      const alone = e.liveBuffers;
      await e.setBlend({ model: second });
      const blended = e.liveBuffers;
      expect(blended).toBeGreaterThan(alone);
      await e.setBlend({ model: second, amount: 0.25 });
      expect(e.liveBuffers).toBe(blended);
      await e.setBlend(null);
      expect(e.liveBuffers).toBe(alone);
    } finally {
      e.destroy();
    }
  });
});
