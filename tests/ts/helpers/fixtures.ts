import { readFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { decodeFloat32 } from '../../../src/base64.js';
import type { NcaEngine } from '../../../src/engine.js';
import { type NcaModel, parseModelText } from '../../../src/model.js';
import type { ScalarOrMap } from '../../../src/params.js';
import type { SolverName } from '../../../src/tableaux.js';

// Readers for the fixtures nca-fixtures writes (tests/fixtures/README.md).

export const FIXTURES = resolve(process.env['NCA_FIXTURES'] ?? join(import.meta.dirname, '..', '..', 'fixtures'));

export function readJson(...parts: string[]): unknown {
  return JSON.parse(readFileSync(join(FIXTURES, ...parts), 'utf8'));
}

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

export interface Golden {
  readonly model: NcaModel;
  readonly onnx: Uint8Array;
  readonly height: number;
  readonly width: number;
  readonly seed: number;
  readonly noiseLevel: number;
  readonly initial: Float32Array;
  /** f(initial) at dx = dy = 1, when the fixture carries it. */
  readonly field?: Float32Array;
  readonly cases: readonly GoldenCase[];
}

interface RawCase {
  solver: SolverName;
  dt: number;
  steps: number;
  dx: number | { map: string };
  dy: number | { map: string };
  angle?: number | { map: string };
  state: string;
}

interface RawGolden {
  model: string;
  height: number;
  width: number;
  seed: number;
  noise_level: number;
  initial: string;
  field?: string;
  cases: RawCase[];
}

/** The golden sets: one folder per Laplacian split (the noise-nca one holds only dx != dy cases). */
export const GOLDEN_FOLDERS = ['golden', 'golden-noise-nca'] as const;
export type GoldenFolder = (typeof GOLDEN_FOLDERS)[number];

const cached = new Map<string, Golden>();

/** A golden set; `fixtures` is the fixtures folder (the GPU benchmark passes the one it carries). */
export function loadGolden(folder: GoldenFolder = 'golden', fixtures: string = FIXTURES): Golden {
  const dir = join(fixtures, folder);
  const hit = cached.get(dir);
  if (hit) return hit;
  const raw = JSON.parse(readFileSync(join(dir, 'golden.json'), 'utf8')) as RawGolden;
  const model = parseModelText(readFileSync(join(dir, raw.model), 'utf8'));
  const onnxName = model.files.onnx ?? 'field.onnx';
  const onnx = new Uint8Array(readFileSync(join(dir, onnxName)));
  const plane = raw.height * raw.width;
  const n = model.channels * plane;
  const spacing = (v: RawCase['dx'], name: string): ScalarOrMap => (typeof v === 'number' ? v : decodeFloat32(v.map, plane, name));
  const spacingLabel = (v: RawCase['dx']): string => (typeof v === 'number' ? String(v) : 'map');
  // Cases without an angle keep their titles (tests match the two golden sets' cases by title).
  const angleLabel = (v: RawCase['angle']): string => (v === undefined ? '' : ` angle=${spacingLabel(v)}`);
  const golden: Golden = {
    model,
    onnx,
    height: raw.height,
    width: raw.width,
    seed: raw.seed,
    noiseLevel: raw.noise_level,
    initial: decodeFloat32(raw.initial, n, 'initial'),
    ...(raw.field ? { field: decodeFloat32(raw.field, n, 'field') } : {}),
    cases: raw.cases.map((c, i) => ({
      solver: c.solver,
      dt: c.dt,
      steps: c.steps,
      dx: spacing(c.dx, `cases[${i}].dx`),
      dy: spacing(c.dy, `cases[${i}].dy`),
      angle: c.angle === undefined ? 0 : spacing(c.angle, `cases[${i}].angle`),
      state: decodeFloat32(c.state, n, `cases[${i}].state`),
      title: `${c.solver} dt=${c.dt} steps=${c.steps} dx=${spacingLabel(c.dx)} dy=${spacingLabel(c.dy)}${angleLabel(c.angle)}`,
    })),
  };
  cached.set(dir, golden);
  return golden;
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

export function maxAbs(a: Float32Array): number {
  let m = 0;
  for (const v of a) m = Math.max(m, Math.abs(v));
  return m;
}

/** Creates an engine, takes `steps` steps, reads the state and destroys the engine. */
export async function stateAfter(create: () => Promise<NcaEngine>, steps: number): Promise<Float32Array> {
  const e = await create();
  try {
    await e.step(steps);
    return await e.readState();
  } finally {
    e.destroy();
  }
}

/** Bitwise equality of two float arrays (NaN payloads and signed zeros included). */
export function sameBits(a: Float32Array, b: Float32Array): boolean {
  return Buffer.from(a.buffer, a.byteOffset, a.byteLength).equals(Buffer.from(b.buffer, b.byteOffset, b.byteLength));
}
