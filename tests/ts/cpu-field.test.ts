import { describe, expect, it } from 'vitest';
import { LegacyCpuEngine } from '../../bench/legacy-cpu/cpu-engine.js';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { combineInto, combineReference, findDivergence } from '../../src/cpu/cpu-math.js';
import { MAX_DEFAULT_THREADS, NOT_ISOLATED_REASON, OrtField, planThreads, type ThreadEnvironment } from '../../src/cpu/ort-field.js';
import { EngineConfigError } from '../../src/errors.js';
import type { Term } from '../../src/solvers/solver.js';
import { SOLVER_NAMES } from '../../src/solvers/tableaux.js';
import { loadGolden, sameBits, stateAfter } from './helpers/fixtures.js';

// The CPU engine's field and stage arithmetic after the CPU engine's rewrite: thread planning, the unrolled
// stage combinations (the same bits as the plain loop), and the engine as a whole giving
// the same bits as the engine before it (bench/legacy-cpu/, onnxruntime-web's Node build).
// Threads themselves need a cross-origin isolated page: tests/e2e/cpu-threads.spec.ts.

const page = (over: Partial<ThreadEnvironment> = {}): ThreadEnvironment => ({ node: false, crossOriginIsolated: true, sharedArrayBuffer: true, cores: 2, ...over });

describe('planThreads', () => {
  it('gives a cross-origin isolated page up to 4 threads, one per core', () => {
    expect(planThreads(undefined, page()).count).toBe(2);
    expect(planThreads(undefined, page({ cores: 16 })).count).toBe(MAX_DEFAULT_THREADS);
    expect(planThreads(undefined, page({ cores: 1 }))).toMatchObject({ count: 1, reason: expect.stringContaining('one core') });
    expect(planThreads(3, page())).toMatchObject({ count: 3, reason: expect.stringContaining('as asked') });
  });

  it('falls back to one thread, saying why, without isolation, without SharedArrayBuffer, in Node, or when asked', () => {
    expect(planThreads(2, page({ crossOriginIsolated: false }))).toEqual({ count: 1, reason: NOT_ISOLATED_REASON });
    expect(planThreads(undefined, page({ sharedArrayBuffer: false }))).toEqual({ count: 1, reason: NOT_ISOLATED_REASON });
    expect(planThreads(undefined, page({ node: true }))).toMatchObject({ count: 1, reason: expect.stringContaining('Node') });
    expect(planThreads(1, page())).toMatchObject({ count: 1, reason: expect.stringContaining('as asked') });
    expect(NOT_ISOLATED_REASON).toMatch(/Cross-Origin-Opener-Policy: same-origin.*Cross-Origin-Embedder-Policy: require-corp or credentialless/);
  });

  it('refuses counts that are not positive integers', () => {
    for (const bad of [0, -1, 1.5, Number.NaN, 65]) expect(() => planThreads(bad, page())).toThrow(EngineConfigError);
  });

  it('in this process (Node): one thread, and the engine says so', async () => {
    const golden = loadGolden();
    const e = await CpuEngine.create(golden.model, golden.onnx, { width: 8, height: 8, cpuThreads: 2 });
    try {
      expect(e.threads.count).toBe(1);
      expect(e.threads.reason).toContain('Node');
    } finally {
      e.destroy();
    }
  });
});

describe('stage combinations', () => {
  // Values with every special case the reference sum meets: signed zeros, NaN, infinities.
  const special = [0, -0, 1, -1, 0.5, 1e-30, -3.25, Number.NaN, Number.POSITIVE_INFINITY, Number.NEGATIVE_INFINITY];
  const random = (n: number, seed: number, withSpecial: boolean): Float32Array => {
    let s = seed;
    return Float32Array.from({ length: n }, (_, i) => {
      s = (Math.imul(s, 1664525) + 1013904223) >>> 0;
      if (withSpecial && i % 17 === 0) return special[(s >>> 8) % special.length] ?? 0;
      return (s / 2 ** 32 - 0.5) * 4;
    });
  };

  it.each([1, 2, 3, 4, 5])('%i terms: the same bits as the plain loop (signed zeros, NaN and infinities included)', (count) => {
    const plane = 7 * 5;
    const n = 3 * plane;
    const k = Array.from({ length: 5 }, (_, i) => random(n, 11 + i, true));
    const terms: Term[] = Array.from({ length: count }, (_, i) => ({ stage: (i * 3) % 5, coef: [1 / 6, 1 / 3, -0.5, 2 / 3, 1][i] ?? 1 }));
    for (const withSpecial of [false, true]) {
      const base = random(n, 3, withSpecial);
      const dt = random(plane, 5, false).map((v) => Math.abs(v) + 0.01);
      const fast = new Float32Array(n);
      const ref = new Float32Array(n);
      combineInto(fast, base, dt, terms, k, plane);
      combineReference(ref, base, dt, terms, k, plane);
      expect(sameBits(fast, ref)).toBe(true);
    }
  });

  it('checks its buffers', () => {
    const a = new Float32Array(8);
    expect(() => combineInto(a, a, new Float32Array(4), [{ stage: 1, coef: 1 }], [a], 4)).toThrow(RangeError);
    expect(() => combineInto(a, a, new Float32Array(3), [{ stage: 0, coef: 1 }], [a], 4)).toThrow(RangeError);
    expect(() => combineInto(a, a, new Float32Array(4), [{ stage: 0, coef: 1 }], [new Float32Array(4)], 4)).toThrow(RangeError);
  });

  it('findDivergence: non-finite first, then the bound', () => {
    expect(findDivergence(Float32Array.from([0, 1, -2]), 10)).toBeNull();
    expect(findDivergence(Float32Array.from([0, 11, -2]), 10)).toBe('overflow');
    expect(findDivergence(Float32Array.from([0, -11, -2]), 10)).toBe('overflow');
    expect(findDivergence(Float32Array.from([11, Number.NaN]), 10)).toBe('nonfinite');
    expect(findDivergence(Float32Array.from([Number.NEGATIVE_INFINITY]), 10)).toBe('nonfinite');
    expect(findDivergence(Float32Array.from([10]), 10)).toBeNull();
  });
});

describe('the field', () => {
  it("returns onnxruntime-web's own array (a new one per call), or fills `out`", async () => {
    const golden = loadGolden();
    const field = await OrtField.create(golden.onnx, golden.model.channels, golden.height, golden.width, 1);
    try {
      const a = await field.evaluate(golden.initial);
      const b = await field.evaluate(golden.initial);
      expect(a).not.toBe(b);
      expect(sameBits(a, b)).toBe(true);
      const out = new Float32Array(a.length);
      expect(await field.evaluate(golden.initial, out)).toBe(out);
      expect(sameBits(out, a)).toBe(true);
    } finally {
      await field.release();
    }
  });
});

describe('the engine against the legacy engine', () => {
  const golden = loadGolden();
  const dtMap = Float32Array.from({ length: 40 * 24 }, (_, i) => 0.2 + (i % 5) * 0.15);
  it.each(SOLVER_NAMES.map((s) => [s] as const))('%s: bit-identical states (dt 0.5, and a dt map with dx 1.5)', async (solver) => {
    for (const options of [{ dt: 0.5 }, { dt: dtMap, dx: 1.5 }]) {
      const opts = { width: 40, height: 24, seed: 5, solver, ...options };
      const now = await stateAfter(() => CpuEngine.create(golden.model, golden.onnx, { ...opts, cpuThreads: 1 }), 4);
      const before = await stateAfter(() => LegacyCpuEngine.create(golden.model, golden.onnx, opts), 4);
      expect(sameBits(now, before)).toBe(true);
    }
  });
});
