import { afterAll, beforeAll, expect, it } from 'vitest';
import { GpuBackend } from '../../src/gpu/gpu-backend.js';
import { GpuEngine } from '../../src/gpu/gpu-engine.js';
import { PAIRS } from '../../src/solvers/pairs.js';
import { planPair } from '../../src/solvers/solver.js';
import { attemptsOf, loadAdaptiveGolden, maxRelDiff, replay, runController, ADAPTIVE_TOLERANCES as TOL } from './helpers/adaptive.js';
import { maxAbsDiff } from './helpers/fixtures.js';
import { describeGpu, type GpuHandle, getGpu, newDevice, releaseGpu, withValidation } from './helpers/gpu.js';

// The WebGPU engine's adaptive solvers (bs3, dopri5) on Dawn against the PyTorch fixture
// tests/fixtures/golden-adaptive: the error norm reduced on the GPU (shaders/error-norm.wgsl,
// shaders/sum.wgsl), one float read back per attempt. The recorded attempts replayed on the
// backend (error norms, final state), and the engine's own controller (accepted dts,
// rejections, final state). Tolerances and why: ADAPTIVE_TOLERANCES in tests/ts/helpers/adaptive.ts.
const set = loadAdaptiveGolden();
const size = { width: set.width, height: set.height, seed: set.seed };
const gpuHandle: GpuHandle | null = await getGpu();

describeGpu('WebGPU engine (Dawn): adaptive solvers vs the PyTorch fixture', gpuHandle, () => {
  let device: GPUDevice;
  let engine: GpuEngine;

  beforeAll(async () => {
    if (!gpuHandle) return;
    device = await newDevice('nca adaptive test device');
    engine = await GpuEngine.create(set.model, { ...size, device });
  });

  afterAll(async () => {
    engine?.destroy();
    device?.destroy();
    await releaseGpu();
  });

  it.each(set.cases.map((c) => [c.title, c] as const))('replays %s: error norms and final state', async (_t, c) => {
    const grid = { width: set.width, height: set.height, divergenceBound: 10 };
    const backend = new GpuBackend(device, 'external', set.model, grid, { gpuerror: () => {}, devicelost: () => {} });
    try {
      const { errors, state } = await withValidation(device, async () => {
        backend.setPlan(planPair(PAIRS[c.solver]));
        backend.setDt(new Float32Array(set.width * set.height).fill(1));
        backend.setSpacing(1, 1);
        backend.seed(set.seed);
        const errors = await replay(backend, c);
        return { errors, state: await backend.read() };
      });
      const rel = maxRelDiff(
        errors,
        attemptsOf(c).map((a) => a.error),
      );
      console.info(`GPU replay ${c.title}: error norms max rel diff ${rel.toExponential(2)}, state max abs diff ${maxAbsDiff(state, c.state).toExponential(2)}`);
      expect(rel).toBeLessThanOrEqual(TOL.errorRel);
      expect(maxAbsDiff(state, set.initial)).toBeGreaterThan(100 * TOL.state);
      expect(maxAbsDiff(state, c.state)).toBeLessThanOrEqual(TOL.state);
    } finally {
      backend.destroy(Promise.resolve());
    }
  });

  it.each(set.cases.map((c) => [c.title, c] as const))('its controller on %s: dts, rejections, state', async (_t, c) => {
    const run = await withValidation(device, () => runController(engine, set.seed, c));
    const rel = maxRelDiff(
      run.dts,
      c.steps.map((s) => s.dt),
    );
    console.info(`GPU controller ${c.title}: accepted dts max rel diff ${rel.toExponential(2)}, state max abs diff ${maxAbsDiff(run.state, c.state).toExponential(2)}`);
    expect(rel).toBeLessThanOrEqual(TOL.dtRel);
    expect(run.rejected).toEqual(c.steps.map((s) => s.rejected.length));
    expect(maxAbsDiff(run.state, c.state)).toBeLessThanOrEqual(TOL.state);
    expect(engine.adaptive?.accepted).toBe(c.steps.length);
    expect(engine.steps).toBe(c.steps.length);
  });

  it('a fixed-step solver after an adaptive one uses its own dt again', async () => {
    const fixed = await GpuEngine.create(set.model, { ...size, device, solver: 'rk4', dt: 0.5 });
    try {
      await fixed.step(3);
      const want = await fixed.readState();
      await engine.reset(set.seed);
      engine.setSolver('dopri5');
      await engine.step(2);
      await engine.reset(set.seed);
      engine.setSolver('rk4');
      engine.setDt(0.5);
      await engine.step(3);
      expect(maxAbsDiff(await engine.readState(), want)).toBe(0);
      expect(engine.adaptive).toBeNull();
    } finally {
      fixed.destroy();
    }
  });
});
