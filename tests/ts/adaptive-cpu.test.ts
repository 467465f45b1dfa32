import { afterAll, beforeAll, describe, expect, it, vi } from 'vitest';
import { BlendedOrtField } from '../../src/cpu/blended-field.js';
import { CpuBackend } from '../../src/cpu/cpu-backend.js';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { OrtField } from '../../src/cpu/ort-field.js';
import type { DivergedEvent } from '../../src/engine/engine.js';
import { EngineConfigError } from '../../src/errors.js';
import { PAIRS } from '../../src/solvers/pairs.js';
import { planPair } from '../../src/solvers/solver.js';
import { attemptsOf, loadAdaptiveGolden, maxRelDiff, replay, runController, ADAPTIVE_TOLERANCES as TOL } from './helpers/adaptive.js';
import { maxAbsDiff } from './helpers/fixtures.js';

// The CPU engine's adaptive solvers (bs3, dopri5) against the PyTorch fixture
// tests/fixtures/golden-adaptive: the recorded attempts replayed on the backend (error norms,
// final state), and the engine's own controller (accepted dts, rejections, field evaluations,
// final state). Tolerances and why: ADAPTIVE_TOLERANCES in tests/ts/helpers/adaptive.ts.
const set = loadAdaptiveGolden();
const size = { width: set.width, height: set.height, seed: set.seed };

describe('CPU engine: adaptive solvers vs the PyTorch fixture', () => {
  let engine: CpuEngine;
  beforeAll(async () => {
    engine = await CpuEngine.create(set.model, set.onnx, size);
  });
  afterAll(() => {
    engine.destroy();
    vi.restoreAllMocks();
  });

  it.each(set.cases.map((c) => [c.title, c] as const))('replays %s: error norms and final state', async (_t, c) => {
    const field = await OrtField.create(set.onnx, set.model.channels, set.height, set.width, 1);
    const backend = new CpuBackend(new BlendedOrtField(field, set.width * set.height), {
      channels: set.model.channels,
      width: set.width,
      height: set.height,
      noiseLevel: set.model.noiseLevel,
      divergenceBound: 10,
    });
    try {
      backend.setPlan(planPair(PAIRS[c.solver]));
      backend.setSpacing(1, 1);
      backend.seed(set.seed);
      const errors = await replay(backend, c);
      const rel = maxRelDiff(
        errors,
        attemptsOf(c).map((a) => a.error),
      );
      const state = await backend.read();
      console.info(`CPU replay ${c.title}: error norms max rel diff ${rel.toExponential(2)}, state max abs diff ${maxAbsDiff(state, c.state).toExponential(2)}`);
      expect(rel).toBeLessThanOrEqual(TOL.errorRel);
      expect(maxAbsDiff(state, set.initial)).toBeGreaterThan(100 * TOL.state);
      expect(maxAbsDiff(state, c.state)).toBeLessThanOrEqual(TOL.state);
    } finally {
      await field.release();
    }
  });

  it.each(set.cases.map((c) => [c.title, c] as const))('its controller on %s: dts, rejections, evaluations, state', async (_t, c) => {
    const evaluate = vi.spyOn(OrtField.prototype, 'evaluate');
    const run = await runController(engine, set.seed, c);
    const calls = evaluate.mock.calls.length;
    evaluate.mockRestore();
    const rel = maxRelDiff(
      run.dts,
      c.steps.map((s) => s.dt),
    );
    console.info(`CPU controller ${c.title}: accepted dts max rel diff ${rel.toExponential(2)}, state max abs diff ${maxAbsDiff(run.state, c.state).toExponential(2)}`);
    expect(rel).toBeLessThanOrEqual(TOL.dtRel);
    expect(run.rejected).toEqual(c.steps.map((s) => s.rejected.length));
    // FSAL: f(initial), the starting step size's trial (unless given), then stages - 1 per attempt.
    expect(calls).toBe(c.evaluations);
    expect(maxAbsDiff(run.state, c.state)).toBeLessThanOrEqual(TOL.state);
    const stats = engine.adaptive;
    expect(stats?.accepted).toBe(c.steps.length);
    expect(stats?.time).toBeCloseTo(c.steps.at(-1)?.t ?? 0, 3);
    expect(engine.steps).toBe(c.steps.length);
  });

  it('setSolver and setTolerance validate at once with typed errors', () => {
    expect(() => engine.setSolver('rk45' as 'rk4')).toThrow(EngineConfigError);
    expect(() => engine.setTolerance({ rtol: -1 })).toThrow(EngineConfigError);
    expect(() => engine.setTolerance({ atol: Number.NaN })).toThrow(EngineConfigError);
    expect(() => engine.setTolerance({ dtMin: 100 })).toThrow(EngineConfigError);
    engine.setSolver('bs3');
    expect(engine.solver).toBe('bs3');
    engine.setTolerance({ rtol: 1e-4 });
    expect(engine.tolerance.rtol).toBe(1e-4);
    engine.setTolerance({ rtol: 1e-3 });
  });

  it('a step size below dtMin stops the step and is reported once as diverged (stepsize), not a hang', async () => {
    const events: DivergedEvent[] = [];
    const off = engine.on('diverged', (e) => events.push(e));
    try {
      await engine.reset(set.seed);
      engine.setSolver('dopri5');
      engine.setTolerance({ rtol: 1e-8, atol: 1e-10, dtMin: 0.5, firstDt: 2 });
      await engine.step(3);
      await engine.step(1);
      expect(engine.steps).toBe(0);
      expect(events).toHaveLength(1);
      expect(events[0]?.reason).toBe('stepsize');
      expect(events[0]?.message).toMatch(/dtMin = 0.5/);
      expect(maxAbsDiff(await engine.readState(), set.initial)).toBe(0);
    } finally {
      off();
      engine.setTolerance({ rtol: 1e-3, atol: 1e-6, dtMin: 1e-4, firstDt: undefined });
    }
  });

  it('a non-finite state is reported as nonfinite', async () => {
    const events: DivergedEvent[] = [];
    const off = engine.on('diverged', (e) => events.push(e));
    try {
      await engine.reset(set.seed);
      engine.setSolver('bs3');
      const bad = set.initial.slice();
      bad[5] = Number.NaN;
      await engine.writeState(bad);
      await engine.step(1);
      expect(events.map((e) => e.reason)).toEqual(['nonfinite']);
    } finally {
      off();
    }
  });
});
