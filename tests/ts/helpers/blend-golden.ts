import { readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import type { ScalarOrMap } from '../../../src/engine/params.js';
import type { LoadedModel } from '../../../src/load/load.js';
import { decodeFloat32 } from '../../../src/model/base64.js';
import { parseModelText } from '../../../src/model/model.js';
import type { SolverName } from '../../../src/solvers/tableaux.js';
import { FIXTURES } from './fixtures.js';

// tests/fixtures/golden-blend/ (tests/fixtures/README.md): two models and PyTorch rollouts of
// their blended field, (1 - a) f_first + a f_second.

export interface BlendCase {
  readonly solver: SolverName;
  readonly dt: number;
  readonly steps: number;
  readonly amount: ScalarOrMap;
  readonly dx: number;
  readonly dy: number;
  readonly state: Float32Array;
  readonly title: string;
}

export interface BlendGolden {
  readonly first: Required<LoadedModel>;
  readonly second: Required<LoadedModel>;
  readonly width: number;
  readonly height: number;
  readonly seed: number;
  readonly initial: Float32Array;
  /** The blended field of the initial state at a = 0.5. */
  readonly fieldHalf: Float32Array;
  readonly cases: readonly BlendCase[];
}

interface RawBlendGolden {
  first: string;
  second: string;
  height: number;
  width: number;
  seed: number;
  initial: string;
  field_half: string;
  cases: { solver: SolverName; dt: number; steps: number; amount: number | { map: string }; dx: number; dy: number; state: string }[];
}

function loaded(dir: string, file: string): Required<LoadedModel> {
  const model = parseModelText(readFileSync(join(dir, file), 'utf8'));
  return { model, onnx: new Uint8Array(readFileSync(join(dir, dirname(file), model.files.onnx ?? 'field.onnx'))) };
}

export function loadBlendGolden(): BlendGolden {
  const dir = join(FIXTURES, 'golden-blend');
  const raw = JSON.parse(readFileSync(join(dir, 'golden.json'), 'utf8')) as RawBlendGolden;
  const first = loaded(dir, raw.first);
  const plane = raw.height * raw.width;
  const n = first.model.channels * plane;
  return {
    first,
    second: loaded(dir, raw.second),
    width: raw.width,
    height: raw.height,
    seed: raw.seed,
    initial: decodeFloat32(raw.initial, n, 'initial'),
    fieldHalf: decodeFloat32(raw.field_half, n, 'field_half'),
    cases: raw.cases.map((c, i) => ({
      ...c,
      amount: typeof c.amount === 'number' ? c.amount : decodeFloat32(c.amount.map, plane, `cases[${i}].amount`),
      state: decodeFloat32(c.state, n, `cases[${i}].state`),
      title: `${c.solver} dt=${c.dt} amount=${typeof c.amount === 'number' ? c.amount : 'map'} dx=${c.dx}`,
    })),
  };
}
