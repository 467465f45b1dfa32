import { describe, expect, it } from 'vitest';
import { DEFAULT_DIVERGENCE_BOUND } from '../../src/engine/engine.js';
import { ModelRangeError } from '../../src/errors.js';
import { IDENTITY_STENCIL, SOBEL_X_STENCIL } from '../../src/model/constants.generated.js';
import { DEFAULT_LAPLACIAN_SPLIT, FILTERS, LAPLACIAN_SPLITS, MODEL_LIMITS, parseModel } from '../../src/model/model.js';
import { SOLVER_NAMES, TABLEAUX } from '../../src/solvers/tableaux.js';
import { readJson } from './helpers/fixtures.js';
import { SOBEL_X, SOBEL_Y, transpose3 } from './helpers/reference.js';

// tests/fixtures/constants.json, written by nca-fixtures from the Python definitions, is the
// one contract for the numbers both sides use; here every TypeScript definition is checked
// against it (tools/train_py/tests/test_constants.py checks the Python side).

type Grid = number[][];
interface Constants {
  version: number;
  divergence_bound: number;
  model_limits: { channels: [number, number]; hidden: [number, number]; noise_level: [number, number] };
  default_laplacian_split: string;
  filters: string[];
  stencils: Record<'identity' | 'sobel_x' | 'sobel_y' | 'laplacian', Grid>;
  laplacian_splits: Record<string, { lap_x: Grid; lap_y: Grid }>;
  solvers: string[];
  tableaux: Record<string, { a: Grid; b: number[]; c: number[]; order: number }>;
}

const C = readJson('constants.json') as Constants;
const flat = (g: Grid): number[] => g.flat();

describe('constants contract (tests/fixtures/constants.json)', () => {
  it('is version 1', () => {
    expect(C.version).toBe(1);
  });

  it('divergence bound', () => {
    expect(DEFAULT_DIVERGENCE_BOUND).toBe(C.divergence_bound);
  });

  it('model limits, as stated and as the loader enforces them', () => {
    expect([MODEL_LIMITS.minChannels, MODEL_LIMITS.maxChannels]).toEqual(C.model_limits.channels);
    expect([MODEL_LIMITS.minHidden, MODEL_LIMITS.maxHidden]).toEqual(C.model_limits.hidden);
    const golden = readJson('golden', 'model.json') as Record<string, unknown>;
    for (const field of ['channels', 'hidden'] as const) {
      const [lo, hi] = C.model_limits[field];
      for (const bad of [lo - 1, hi + 1]) expect(() => parseModel({ ...golden, [field]: bad }), `${field} ${bad}`).toThrow(ModelRangeError);
    }
    // noise_level: (lo, hi].
    const [lo, hi] = C.model_limits.noise_level;
    expect([MODEL_LIMITS.minNoiseLevel, MODEL_LIMITS.maxNoiseLevel]).toEqual([lo, hi]);
    for (const bad of [lo, hi + 1]) expect(() => parseModel({ ...golden, noise_level: bad }), `noise_level ${bad}`).toThrow(ModelRangeError);
    expect(parseModel({ ...golden, noise_level: hi }).noiseLevel).toBe(hi);
  });

  it('filters, in feature order', () => {
    expect([...FILTERS]).toEqual(C.filters);
  });

  it('Sobel stencils of the plain-loop reference', () => {
    expect(SOBEL_X).toEqual(flat(C.stencils.sobel_x));
    expect(SOBEL_Y).toEqual(flat(C.stencils.sobel_y));
  });

  it('identity and Sobel stencils of the generated constants (the ONNX graph check)', () => {
    expect([...IDENTITY_STENCIL]).toEqual(flat(C.stencils.identity));
    expect([...SOBEL_X_STENCIL]).toEqual(flat(C.stencils.sobel_x));
  });

  it('both Laplacian splits (lap_y = lap_x transposed) and the default split', () => {
    expect(Object.keys(LAPLACIAN_SPLITS).sort()).toEqual(Object.keys(C.laplacian_splits).sort());
    for (const [name, lapX] of Object.entries(LAPLACIAN_SPLITS)) {
      const want = C.laplacian_splits[name];
      const lapY = transpose3(lapX);
      expect([...lapX], name).toEqual(flat(want?.lap_x ?? []));
      expect(lapY, name).toEqual(flat(want?.lap_y ?? []));
      // Both halves sum to the Laplacian at dx = dy.
      const sum = lapX.map((v, i) => v + (lapY[i] ?? Number.NaN));
      expect(sum, name).toEqual(flat(C.stencils.laplacian));
    }
    expect(DEFAULT_LAPLACIAN_SPLIT).toBe(C.default_laplacian_split);
  });

  it('solvers in tableau order, with the same coefficients', () => {
    expect([...SOLVER_NAMES]).toEqual(C.solvers);
    for (const name of SOLVER_NAMES) {
      const t = TABLEAUX[name];
      const want = C.tableaux[name];
      expect({ a: t.a, b: t.b, c: t.c, order: t.order }, name).toEqual(want);
    }
  });
});
