import { afterAll, beforeAll, describe, expect, it, vi } from 'vitest';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { OrtField } from '../../src/cpu/ort-field.js';
import { EngineConfigError, EngineDestroyedError } from '../../src/errors.js';
import { GOLDEN_FOLDERS, loadGolden, maxAbs, maxAbsDiff, sameBits, stateAfter } from './helpers/fixtures.js';
import { referenceRun } from './helpers/reference.js';

// The CPU engine (onnxruntime-web wasm + TypeScript stages) against the PyTorch golden
// fixtures. Tolerance: max abs error <= 1e-4 (tests/fixtures/README.md).
const TOLERANCE = 1e-4;

const golden = loadGolden();
const size = { width: golden.width, height: golden.height, seed: golden.seed };

describe.each(GOLDEN_FOLDERS)('CPU engine vs PyTorch golden fixtures (%s)', (folder) => {
  const set = loadGolden(folder);
  let engine: CpuEngine;
  beforeAll(async () => {
    engine = await CpuEngine.create(set.model, set.onnx, size);
  });
  afterAll(() => engine.destroy());

  it('starts from the fixture initial state exactly', async () => {
    expect(maxAbsDiff(await engine.readState(), set.initial)).toBe(0);
  });

  it.each(set.cases.map((c) => [c.title, c] as const))('%s', async (_title, c) => {
    await engine.reset(set.seed);
    engine.setSolver(c.solver);
    engine.setDt(c.dt);
    engine.setSpacing(c.dx, c.dy);
    engine.setAngle(c.angle);
    await engine.step(c.steps);
    const state = await engine.readState();
    const err = maxAbsDiff(state, c.state);
    // The dynamics must actually move the state, or the comparison proves nothing.
    expect(maxAbsDiff(c.state, set.initial)).toBeGreaterThan(100 * TOLERANCE);
    expect(err).toBeLessThanOrEqual(TOLERANCE);
    expect(engine.steps).toBe(c.steps);
  });
});

describe('Laplacian split fixtures', () => {
  it('hold the same weights under the noise-nca split, with states the split visibly changes', () => {
    const other = loadGolden('golden-noise-nca');
    expect([golden.model.laplacianSplit, other.model.laplacianSplit]).toEqual(['separable', 'noise-nca']);
    expect(sameBits(other.model.w1, golden.model.w1) && sameBits(other.model.w2, golden.model.w2)).toBe(true);
    for (const c of other.cases) {
      const same = golden.cases.find((g) => g.title === c.title);
      expect(same, c.title).toBeDefined();
      // dx != dy in every noise-nca case, so an engine that ignored the split would fail it.
      expect(maxAbsDiff(c.state, same?.state ?? c.state), c.title).toBeGreaterThan(100 * TOLERANCE);
    }
  });
});

describe.each(GOLDEN_FOLDERS)('field.onnx through onnxruntime-web wasm (%s)', (folder) => {
  const set = loadGolden(folder);
  it.skipIf(set.field === undefined)('f(initial) equals the PyTorch field within 1e-5', async () => {
    const field = await OrtField.create(set.onnx, set.model.channels, set.height, set.width);
    try {
      const out = new Float32Array(set.initial.length);
      await field.evaluate(set.initial, out);
      expect(maxAbsDiff(out, set.field ?? new Float32Array(0))).toBeLessThanOrEqual(1e-5);
    } finally {
      await field.release();
    }
  });
});

describe('CPU engine behaviour', () => {
  it('is bit-identical across repeated runs and engines', async () => {
    const run = (): Promise<Float32Array> => stateAfter(() => CpuEngine.create(golden.model, golden.onnx, { ...size, solver: 'rk4', dt: 0.5 }), 3);
    const a = await run();
    const b = await run();
    expect(sameBits(a, b)).toBe(true);
    expect(maxAbs(a)).toBeGreaterThan(0);
  });

  it('takes a per-pixel dt map (local time steps) like the plain-loop reference', async () => {
    const cells = golden.width * golden.height;
    const dt = Float32Array.from({ length: cells }, (_, i) => 0.2 + (i % 9) * 0.1);
    const dy = Float32Array.from({ length: cells }, (_, i) => 0.75 + (i % 4) * 0.25);
    const got = await stateAfter(() => CpuEngine.create(golden.model, golden.onnx, { ...size, solver: 'heun', dt, dx: 1.5, dy }), 3);
    const want = referenceRun(
      golden.model,
      golden.seed,
      golden.height,
      golden.width,
      'heun',
      dt,
      new Float32Array(cells).fill(1 / 1.5),
      dy.map((v) => 1 / v),
      3,
    );
    expect(maxAbsDiff(got, want)).toBeLessThanOrEqual(TOLERANCE);
  });

  // A setting made while a step awaits its stages applies from the next step: the step in flight keeps one dt and one angle.
  it.each([
    { setter: 'setDt', options: {}, change: (e: CpuEngine) => e.setDt(0.25), read: (e: CpuEngine) => e.dt, value: 0.25 },
    { setter: 'setAngle', options: { angle: 0.4 }, change: (e: CpuEngine) => e.setAngle(-1.2), read: (e: CpuEngine) => e.angle, value: -1.2 },
  ])('a $setter during a multi-stage step takes effect after it', async ({ options: extra, change, read, value }) => {
    const options = { ...size, solver: 'rk4', dt: 1, ...extra } as const;
    const oneStep = await stateAfter(() => CpuEngine.create(golden.model, golden.onnx, options), 1);
    const ref = await CpuEngine.create(golden.model, golden.onnx, options);
    const e = await CpuEngine.create(golden.model, golden.onnx, options);
    const evaluate = OrtField.prototype.evaluate;
    let calls = 0;
    // The setting changes between RK4's first and second field evaluations, while the step awaits them.
    const spy = vi.spyOn(OrtField.prototype, 'evaluate').mockImplementation(function (this: OrtField, input: Float32Array, out?: Float32Array) {
      calls++;
      if (calls === 1) change(e);
      return evaluate.call(this, input, out);
    });
    try {
      await e.step(1);
      spy.mockRestore();
      expect(calls).toBe(4);
      expect(read(e)).toBe(value);
      expect(sameBits(await e.readState(), oneStep)).toBe(true);
      // The next step runs with the new setting.
      await ref.step(1);
      change(ref);
      await ref.step(1);
      await e.step(1);
      expect(sameBits(await e.readState(), await ref.readState())).toBe(true);
    } finally {
      spy.mockRestore();
      e.destroy();
      ref.destroy();
    }
  });

  it('setters run in call order with the queued work', async () => {
    const e = await CpuEngine.create(golden.model, golden.onnx, { ...size, solver: 'euler' });
    const ref = await CpuEngine.create(golden.model, golden.onnx, { ...size, solver: 'euler' });
    try {
      // Queued without awaiting: each step must use the settings made before it was called.
      const queued = [e.step(1)];
      e.setSolver('heun');
      e.setDt(0.5);
      queued.push(e.step(1));
      e.setSpacing(2, 1);
      queued.push(e.step(1));
      e.setAngle(0.8);
      queued.push(e.step(1));
      const angleMap = Float32Array.from({ length: size.width * size.height }, (_, i) => Math.sin(i * 0.37) * 2);
      e.setAngle(angleMap);
      queued.push(e.step(1));
      expect(e.solver).toBe('heun');
      expect(sameBits(e.angle as Float32Array, angleMap)).toBe(true);
      await Promise.all(queued);
      await ref.step(1);
      ref.setSolver('heun');
      ref.setDt(0.5);
      await ref.step(1);
      ref.setSpacing(2, 1);
      await ref.step(1);
      ref.setAngle(0.8);
      await ref.step(1);
      ref.setAngle(angleMap);
      await ref.step(1);
      expect(sameBits(await e.readState(), await ref.readState())).toBe(true);
    } finally {
      e.destroy();
      ref.destroy();
    }
  });

  it('reset restores the seeded state and clears the step count', async () => {
    const e = await CpuEngine.create(golden.model, golden.onnx, size);
    try {
      await e.step(2);
      expect(e.steps).toBe(2);
      await e.reset();
      expect(e.steps).toBe(0);
      expect(maxAbsDiff(await e.readState(), golden.initial)).toBe(0);
    } finally {
      e.destroy();
    }
  });

  it('reports divergence once as an event', async () => {
    // A bound below the seed's own amplitude (0.5) makes the very first check fire.
    const e = await CpuEngine.create(golden.model, golden.onnx, { ...size, divergenceBound: 0.1 });
    try {
      const events: string[] = [];
      e.on('diverged', (ev) => events.push(`${ev.reason}@${ev.step}`));
      await e.step(1);
      await e.step(1);
      expect(events).toEqual(['overflow@1']);
    } finally {
      e.destroy();
    }
  });

  it('validates options and refuses use after destroy', async () => {
    const e = await CpuEngine.create(golden.model, golden.onnx, size);
    expect(() => e.setDt(-1)).toThrow(EngineConfigError);
    expect(() => e.setDt(new Float32Array(3))).toThrow(EngineConfigError);
    expect(() => e.setSpacing(0, 1)).toThrow(EngineConfigError);
    // @ts-expect-error an unknown solver name is a runtime error too
    expect(() => e.setSolver('rk5')).toThrow(EngineConfigError);
    e.destroy();
    e.destroy();
    expect(e.destroyed).toBe(true);
    expect(() => e.step()).toThrow(EngineDestroyedError);
    expect(() => e.readState()).toThrow(EngineDestroyedError);
  });
});
