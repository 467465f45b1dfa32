import { describe, expect, it } from 'vitest';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { defaultSolver } from '../../src/engine/engine-core.js';
import { ModelRangeError } from '../../src/errors.js';
import type { NcaModel } from '../../src/model/model.js';
import { loadGolden } from './helpers/fixtures.js';

// The solver an engine (and the widget, and the demo) uses when none is asked for: the
// model's training solver, Euler only when the model names none, and never Euler in place
// of a solver the runtime does not know.

const golden = loadGolden();
const withSolver = (solver: string | undefined): NcaModel => {
  const base = golden.model.training ?? { source: 'test', raw: {} };
  const { solver: _old, ...rest } = base;
  return { ...golden.model, training: solver === undefined ? rest : { ...rest, solver } };
};

describe('default solver', () => {
  it('is the training solver, or Euler when the model names none', () => {
    expect(defaultSolver(withSolver('rk4'))).toBe('rk4');
    expect(defaultSolver(withSolver('ssprk3'))).toBe('ssprk3');
    expect(defaultSolver(withSolver(undefined))).toBe('euler');
    const { training: _t, ...untrained } = golden.model;
    expect(defaultSolver(untrained)).toBe('euler');
  });

  it('an unknown training solver is a ModelRangeError naming training.solver, also when an engine is created', async () => {
    const model = withSolver('rk5');
    expect(() => defaultSolver(model)).toThrow(ModelRangeError);
    expect(() => defaultSolver(model)).toThrow(/training\.solver: unknown solver "rk5"/);
    // Without a solver option, creating an engine fails instead of running Euler; an explicit solver is honoured.
    await expect(CpuEngine.create(model, golden.onnx, { width: 8, height: 8 })).rejects.toBeInstanceOf(ModelRangeError);
    const e = await CpuEngine.create(model, golden.onnx, { width: 8, height: 8, solver: 'heun' });
    expect(e.solver).toBe('heun');
    e.destroy();
  });
});
