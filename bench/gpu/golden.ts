import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { isSolverName, type NcaEngine, type NcaModel, parseModelText, type ScalarOrMap, type SolverName } from '../../src/index.js';

// The golden fixtures (tests/fixtures/README.md) read for the GPU check of bench-wgsl.sh, and
// the check itself: the same comparison as tests/ts/gpu-engine.test.ts, through the public API.

/** Max abs error the engines are held to against the PyTorch states. */
export const GOLDEN_TOLERANCE = 1e-4;
/** One folder per Laplacian split; the noise-nca one holds only the dx != dy cases. */
export const GOLDEN_FOLDERS = ['golden', 'golden-noise-nca'] as const;

export interface GoldenCase {
  readonly title: string;
  readonly solver: SolverName;
  readonly dt: number;
  readonly steps: number;
  readonly dx: ScalarOrMap;
  readonly dy: ScalarOrMap;
  readonly state: Float32Array;
}

export interface GoldenSet {
  readonly folder: string;
  readonly model: NcaModel;
  readonly onnx: Uint8Array;
  readonly width: number;
  readonly height: number;
  readonly seed: number;
  readonly initial: Float32Array;
  readonly cases: readonly GoldenCase[];
}

function floats(b64: string, count: number, what: string): Float32Array {
  const bytes = Buffer.from(b64, 'base64');
  if (bytes.length !== 4 * count) throw new RangeError(`${what}: ${bytes.length} bytes, expected ${4 * count}`);
  const out = new Float32Array(count);
  for (let i = 0; i < count; i++) out[i] = bytes.readFloatLE(4 * i);
  return out;
}

function record(v: unknown, what: string): Record<string, unknown> {
  if (typeof v !== 'object' || v === null || Array.isArray(v)) throw new TypeError(`${what} must be an object`);
  return v as Record<string, unknown>;
}

function num(v: unknown, what: string): number {
  if (typeof v !== 'number' || !Number.isFinite(v)) throw new TypeError(`${what} must be a finite number`);
  return v;
}

function str(v: unknown, what: string): string {
  if (typeof v !== 'string') throw new TypeError(`${what} must be a string`);
  return v;
}

function spacing(v: unknown, plane: number, what: string): { value: ScalarOrMap; label: string } {
  if (typeof v === 'number') return { value: v, label: String(v) };
  return { value: floats(str(record(v, what)['map'], `${what}.map`), plane, what), label: 'map' };
}

export function loadGoldenSet(fixtures: string, folder: string): GoldenSet {
  const dir = join(fixtures, folder);
  const raw = record(JSON.parse(readFileSync(join(dir, 'golden.json'), 'utf8')), 'golden.json');
  const model = parseModelText(readFileSync(join(dir, str(raw['model'], 'model')), 'utf8'));
  const onnx = new Uint8Array(readFileSync(join(dir, model.files.onnx ?? 'field.onnx')));
  const height = num(raw['height'], 'height');
  const width = num(raw['width'], 'width');
  const plane = height * width;
  const n = model.channels * plane;
  const rawCases = raw['cases'];
  if (!Array.isArray(rawCases)) throw new TypeError('cases must be an array');
  const cases = rawCases.map((item: unknown, i): GoldenCase => {
    const c = record(item, `cases[${i}]`);
    const solver = str(c['solver'], `cases[${i}].solver`);
    if (!isSolverName(solver)) throw new RangeError(`cases[${i}].solver: unknown solver ${solver}`);
    const dt = num(c['dt'], `cases[${i}].dt`);
    const steps = num(c['steps'], `cases[${i}].steps`);
    const dx = spacing(c['dx'], plane, `cases[${i}].dx`);
    const dy = spacing(c['dy'], plane, `cases[${i}].dy`);
    return {
      title: `${solver} dt=${dt} steps=${steps} dx=${dx.label} dy=${dy.label}`,
      solver,
      dt,
      steps,
      dx: dx.value,
      dy: dy.value,
      state: floats(str(c['state'], `cases[${i}].state`), n, `cases[${i}].state`),
    };
  });
  return { folder, model, onnx, width, height, seed: num(raw['seed'], 'seed'), initial: floats(str(raw['initial'], 'initial'), n, 'initial'), cases };
}

/** Max abs difference; a NaN anywhere counts as infinitely far, so it fails any tolerance. */
export function maxAbsDiff(a: Float32Array, b: Float32Array): number {
  if (a.length !== b.length) throw new RangeError(`length ${a.length} != ${b.length}`);
  let m = 0;
  for (let i = 0; i < a.length; i++) {
    const d = Math.abs((a[i] ?? 0) - (b[i] ?? 0));
    m = Number.isNaN(d) ? Number.POSITIVE_INFINITY : Math.max(m, d);
  }
  return m;
}

export interface GoldenResult {
  readonly set: string;
  readonly title: string;
  readonly maxAbsError: number;
  readonly pass: boolean;
}

/** Runs every case of `set` on `engine` (created for the set's model and grid) and compares. */
export async function checkGoldenSet(engine: NcaEngine, set: GoldenSet): Promise<GoldenResult[]> {
  const results: GoldenResult[] = [];
  const add = (title: string, err: number): void => {
    results.push({ set: set.folder, title, maxAbsError: err, pass: err <= GOLDEN_TOLERANCE });
  };
  await engine.reset(set.seed);
  add('seeded initial state', maxAbsDiff(await engine.readState(), set.initial));
  for (const c of set.cases) {
    await engine.reset(set.seed);
    engine.setSolver(c.solver);
    engine.setDt(c.dt);
    engine.setSpacing(c.dx, c.dy);
    await engine.step(c.steps);
    add(c.title, maxAbsDiff(await engine.readState(), c.state));
  }
  return results;
}
