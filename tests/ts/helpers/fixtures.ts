import { readFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import type { NcaEngine } from '../../../src/engine/engine.js';
import { type NcaModel, parseModelText } from '../../../src/model/model.js';
import { decodeGolden, type Golden, type RawGolden, type RawGoldenHeader } from './golden-format.js';

export { type Golden, type GoldenCase, maxAbsDiff } from './golden-format.js';

// Readers for the fixtures nca-fixtures writes (tests/fixtures/README.md).

export const FIXTURES = resolve(process.env['NCA_FIXTURES'] ?? join(import.meta.dirname, '..', '..', 'fixtures'));

export function readJson(...parts: string[]): unknown {
  return JSON.parse(readFileSync(join(FIXTURES, ...parts), 'utf8'));
}

/** The golden sets: one folder per Laplacian split (the noise-nca one holds only dx != dy cases). */
export const GOLDEN_FOLDERS = ['golden', 'golden-noise-nca'] as const;
export type GoldenFolder = (typeof GOLDEN_FOLDERS)[number];

/** A golden set's folder as files: its golden.json, the model it names (parsed) and that model's onnx bytes. */
export function readGoldenFolder<R extends RawGoldenHeader>(dir: string): { raw: R; model: NcaModel; onnx: Uint8Array } {
  const raw = JSON.parse(readFileSync(join(dir, 'golden.json'), 'utf8')) as R;
  const model = parseModelText(readFileSync(join(dir, raw.model), 'utf8'));
  return { raw, model, onnx: new Uint8Array(readFileSync(join(dir, model.files.onnx ?? 'field.onnx'))) };
}

const cached = new Map<string, Golden>();

/** A golden set; `fixtures` is the fixtures folder (the GPU benchmark passes the one it carries). */
export function loadGolden(folder: GoldenFolder = 'golden', fixtures: string = FIXTURES): Golden {
  const dir = join(fixtures, folder);
  const hit = cached.get(dir);
  if (hit) return hit;
  const { raw, model, onnx } = readGoldenFolder<RawGolden>(dir);
  const golden = decodeGolden(raw, model, onnx);
  cached.set(dir, golden);
  return golden;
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
