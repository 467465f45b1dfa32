import type { ScalarOrMap } from '../../../src/engine/params.js';
import { decodeFloat32 } from '../../../src/model/base64.js';
import type { NcaModel } from '../../../src/model/model.js';
import type { SolverName } from '../../../src/solvers/tableaux.js';

// The golden fixtures' format (tests/fixtures/README.md) decoded in one place, with no Node
// imports, so the Node tests (helpers/fixtures.ts) and the browser page of the CPU-thread spec
// (tests/e2e/pages/cpu-engine.ts) read the same cases: a field one of them forgot (the angle,
// once) cannot make them disagree.

export interface GoldenCase {
  readonly solver: SolverName;
  readonly dt: number;
  readonly steps: number;
  readonly dx: ScalarOrMap;
  readonly dy: ScalarOrMap;
  /** The perception angle in radians; 0 when the case has none. */
  readonly angle: ScalarOrMap;
  readonly state: Float32Array;
  /** Human-readable case name for test titles. */
  readonly title: string;
}

/** What every golden set (fixed-step and adaptive) starts with: the model and its seeded state. */
export interface GoldenHeader {
  readonly model: NcaModel;
  readonly onnx: Uint8Array;
  readonly height: number;
  readonly width: number;
  readonly seed: number;
  readonly initial: Float32Array;
}

/** The header fields of a golden.json, as nca-fixtures writes them for every set. */
export interface RawGoldenHeader {
  model: string;
  height: number;
  width: number;
  seed: number;
  initial: string;
}

export function decodeGoldenHeader(raw: RawGoldenHeader, model: NcaModel, onnx: Uint8Array): GoldenHeader {
  const n = model.channels * raw.height * raw.width;
  return { model, onnx, height: raw.height, width: raw.width, seed: raw.seed, initial: decodeFloat32(raw.initial, n, 'initial') };
}

export interface Golden extends GoldenHeader {
  readonly noiseLevel: number;
  /** f(initial) at dx = dy = 1, when the fixture carries it. */
  readonly field?: Float32Array;
  readonly cases: readonly GoldenCase[];
}

type RawScalarOrMap = number | { map: string };

interface RawCase {
  solver: SolverName;
  dt: number;
  steps: number;
  dx: RawScalarOrMap;
  dy: RawScalarOrMap;
  angle?: RawScalarOrMap;
  state: string;
}

/** golden.json as nca-fixtures writes it. */
export interface RawGolden extends RawGoldenHeader {
  noise_level: number;
  field?: string;
  cases: RawCase[];
}

/** A golden set from its golden.json, the model file it names (parsed) and that model's onnx bytes. */
export function decodeGolden(raw: RawGolden, model: NcaModel, onnx: Uint8Array): Golden {
  const plane = raw.height * raw.width;
  const n = model.channels * plane;
  const scalarOrMap = (v: RawScalarOrMap, name: string): ScalarOrMap => (typeof v === 'number' ? v : decodeFloat32(v.map, plane, name));
  const label = (v: RawScalarOrMap): string => (typeof v === 'number' ? String(v) : 'map');
  // Cases without an angle keep their titles (tests match the two golden sets' cases by title).
  const angleLabel = (v: RawCase['angle']): string => (v === undefined ? '' : ` angle=${label(v)}`);
  return {
    ...decodeGoldenHeader(raw, model, onnx),
    noiseLevel: raw.noise_level,
    ...(raw.field ? { field: decodeFloat32(raw.field, n, 'field') } : {}),
    cases: raw.cases.map((c, i) => ({
      solver: c.solver,
      dt: c.dt,
      steps: c.steps,
      dx: scalarOrMap(c.dx, `cases[${i}].dx`),
      dy: scalarOrMap(c.dy, `cases[${i}].dy`),
      angle: c.angle === undefined ? 0 : scalarOrMap(c.angle, `cases[${i}].angle`),
      state: decodeFloat32(c.state, n, `cases[${i}].state`),
      title: `${c.solver} dt=${c.dt} steps=${c.steps} dx=${label(c.dx)} dy=${label(c.dy)}${angleLabel(c.angle)}`,
    })),
  };
}

export function maxAbsDiff(a: Float32Array, b: Float32Array): number {
  if (a.length !== b.length) throw new RangeError(`length ${a.length} != ${b.length}`);
  let m = 0;
  for (let i = 0; i < a.length; i++) {
    const d = Math.abs((a[i] ?? 0) - (b[i] ?? 0));
    // NaN must fail a tolerance check, so it counts as infinitely far.
    m = Number.isNaN(d) ? Number.POSITIVE_INFINITY : Math.max(m, d);
  }
  return m;
}
