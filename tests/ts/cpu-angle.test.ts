import { describe, expect, it } from 'vitest';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { seededState } from '../../src/engine/noise.js';
import { EngineConfigError } from '../../src/errors.js';
import { loadGolden, maxAbsDiff, sameBits, stateAfter } from './helpers/fixtures.js';
import { referenceRun } from './helpers/reference.js';
import { quarterTurn } from './helpers/rotate.js';

// The CPU engine's perception angle (docs/method.md, "Rotation and alignment of the
// perception"): EngineCore's validation of setAngle, angle 0 as the plain model bit for bit,
// and the turn's direction without any fixture. The golden cases with an angle, setAngle's order
// among the other setters and a setAngle during a step run in cpu-engine.test.ts. Tolerance
// 1e-4, as for the golden fixtures.
const TOLERANCE = 1e-4;

const golden = loadGolden();
const { model, onnx } = golden;
const size = { width: golden.width, height: golden.height, seed: golden.seed };
const cells = golden.width * golden.height;
/** An angle map with every cell different (about -2 to 2 radians). */
const angleMap = Float32Array.from({ length: cells }, (_, i) => Math.sin(i * 0.37) * 2);

describe('CPU engine: the perception angle', () => {
  it('the golden set holds angle cases, a scalar and maps, which an engine that ignored the angle would fail', async () => {
    const cases = golden.cases.filter((c) => c.angle !== 0);
    expect(cases.some((c) => typeof c.angle === 'number')).toBe(true);
    expect(cases.some((c) => typeof c.angle !== 'number')).toBe(true);
    for (const c of cases) {
      const plain = await stateAfter(() => CpuEngine.create(model, onnx, { ...size, solver: c.solver, dt: c.dt, dx: c.dx, dy: c.dy }), c.steps);
      expect(maxAbsDiff(plain, c.state), c.title).toBeGreaterThan(100 * TOLERANCE);
    }
  });

  it('validates the angle at creation and in setAngle, keeping the last good one', async () => {
    for (const bad of [Number.NaN, Number.POSITIVE_INFINITY, new Float32Array(cells - 1), Float32Array.from(angleMap).fill(Number.NaN, 5, 6)]) {
      await expect(CpuEngine.create(model, onnx, { ...size, angle: bad })).rejects.toThrow(EngineConfigError);
    }
    const e = await CpuEngine.create(model, onnx, { ...size, angle: -7.5 });
    try {
      expect(e.angle).toBe(-7.5);
      const refusals = [Number.NaN, Number.NEGATIVE_INFINITY, new Float32Array(cells + 1), Float32Array.from(angleMap).fill(Number.POSITIVE_INFINITY, 9, 10)].map((bad) => {
        try {
          e.setAngle(bad);
        } catch (x) {
          return x;
        }
        return undefined;
      });
      for (const x of refusals) {
        expect(x).toBeInstanceOf(EngineConfigError);
        expect((x as EngineConfigError).option).toBe('angle');
      }
      expect(String(refusals[2])).toMatch(/map has 769 values, expected width \* height = 768/);
      expect(String(refusals[3])).toMatch(/map value 9 must be finite, got Infinity/);
      expect(e.angle).toBe(-7.5);
      // Any finite angle is allowed, and the getter is a copy the caller cannot change the engine through.
      e.setAngle(angleMap);
      const got = e.angle as Float32Array;
      got[0] = 99;
      expect(sameBits(e.angle as Float32Array, angleMap)).toBe(true);
    } finally {
      e.destroy();
    }
  });

  it('angle 0 (the default, a scalar, a map of zeros, or set back from another) is the plain model bit for bit', async () => {
    const run = (extra: object, steps = 2, between?: (e: CpuEngine) => void): Promise<Float32Array> =>
      stateAfter(async () => {
        const e = await CpuEngine.create(model, onnx, { ...size, solver: 'rk4', dt: 0.5, dx: 1.5, ...extra });
        between?.(e);
        return e;
      }, steps);
    const plain = await run({});
    expect(sameBits(await run({ angle: 0 }), plain)).toBe(true);
    expect(sameBits(await run({ angle: new Float32Array(cells) }), plain)).toBe(true);
    expect(sameBits(await run({ angle: angleMap }, 2, (e) => e.setAngle(0)), plain)).toBe(true);
    // ...while an angle does change the result.
    expect(maxAbsDiff(await run({ angle: 0.3 }), plain)).toBeGreaterThan(100 * TOLERANCE);
  });

  it('matches the plain-loop reference with an angle map and spacing maps', async () => {
    const dt = Float32Array.from({ length: cells }, (_, i) => 0.3 + (i % 5) * 0.1);
    const dx = Float32Array.from({ length: cells }, (_, i) => 0.8 + (i % 3) * 0.2);
    const got = await stateAfter(() => CpuEngine.create(model, onnx, { ...size, solver: 'heun', dt, dx, dy: 1.25, angle: angleMap }), 3);
    const invDx = dx.map((v) => 1 / v);
    const invDy = new Float32Array(cells).fill(1 / 1.25);
    const want = referenceRun(model, golden.seed, golden.height, golden.width, 'heun', dt, invDx, invDy, 3, angleMap);
    expect(maxAbsDiff(want, referenceRun(model, golden.seed, golden.height, golden.width, 'heun', dt, invDx, invDy, 3))).toBeGreaterThan(100 * TOLERANCE);
    expect(maxAbsDiff(got, want)).toBeLessThanOrEqual(TOLERANCE);
  });

  it('turns the texture counter-clockwise: pi/2 from a state turned a quarter turn is the plain run turned', async () => {
    const n = 24;
    const opts = { width: n, height: n, seed: 3, solver: 'rk4', dt: 0.5 } as const;
    const u0 = seededState(3, model.channels, n, n, model.noiseLevel);
    const plain = await stateAfter(() => CpuEngine.create(model, onnx, opts), 4);
    const turned = async (angle: number): Promise<Float32Array> =>
      stateAfter(async () => {
        const e = await CpuEngine.create(model, onnx, { ...opts, angle });
        await e.writeState(quarterTurn(u0, model.channels, n));
        return e;
      }, 4);
    const want = quarterTurn(plain, model.channels, n);
    expect(maxAbsDiff(want, quarterTurn(u0, model.channels, n))).toBeGreaterThan(100 * TOLERANCE);
    expect(maxAbsDiff(await turned(Math.PI / 2), want)).toBeLessThanOrEqual(TOLERANCE);
    // The opposite turn, and no turn, read the turned state in the wrong frame.
    expect(maxAbsDiff(await turned(-Math.PI / 2), want)).toBeGreaterThan(100 * TOLERANCE);
    expect(maxAbsDiff(await turned(0), want)).toBeGreaterThan(100 * TOLERANCE);
  });
});
