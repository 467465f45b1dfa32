import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { OrtField } from '../../src/cpu/ort-field.js';
import { seededState } from '../../src/engine/noise.js';
import { NcaError } from '../../src/errors.js';
import { type LoadedModel, loadModel } from '../../src/load/load.js';
import { sha256Hex } from '../../src/load/onnx-digest.js';
import { checkFileRef } from '../../src/model/file-ref.js';
import { LAPLACIAN_SPLITS, MODEL_LIMITS, type NcaModel } from '../../src/model/model.js';
import { checkFieldOnnx } from '../../src/onnx/field-onnx-check.js';
import { isSolverName } from '../../src/solvers/tableaux.js';
import { maxAbsDiff } from './helpers/fixtures.js';
import { startServer, type TestServer } from './helpers/http-server.js';
import { referenceField } from './helpers/reference.js';

// deterministic, seeded mutations of a shipped model (model.json and
// field.onnx) through the real loader over HTTP. Every case either loads into a model that
// validates, whose field.onnx (when it has one) computes model.json's field, or throws one of
// the runtime's typed errors: never a TypeError, RangeError or other raw exception, never a hang.

const ROOT = join(import.meta.dirname, '..', '..');
const SHIPPED = join(ROOT, 'public', 'models', 'bubbly_0101-rk4');
const JSON_TEXT = readFileSync(join(SHIPPED, 'model.json'), 'utf8');
const ONNX = new Uint8Array(readFileSync(join(SHIPPED, 'field.onnx')));
const OTHER_ONNX = new Uint8Array(readFileSync(join(ROOT, 'public', 'models', 'banded_0037-rk4', 'field.onnx')));
const SEED = 20_260_101;
const PER_CASE_MS = 5000;

type Json = null | boolean | number | string | Json[] | { [k: string]: Json };
type Path = readonly (string | number)[];
interface Case {
  readonly title: string;
  readonly json: Uint8Array;
  readonly onnx: Uint8Array;
}

/** mulberry32: a small seeded generator, so every run makes the same cases. */
function rng(seed: number): { int(n: number): number; pick<T>(xs: readonly T[]): T } {
  let a = seed >>> 0;
  const next = (): number => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
  const int = (n: number): number => Math.floor(next() * n);
  return { int, pick: (xs) => xs[int(xs.length)] as (typeof xs)[number] };
}

const enc = (s: string): Uint8Array => new TextEncoder().encode(s);
const doc = (): { [k: string]: Json } => JSON.parse(JSON_TEXT) as { [k: string]: Json };

/** Every path to a value of `v`, the root excluded. */
function paths(v: Json, at: Path = []): Path[] {
  if (v === null || typeof v !== 'object') return [];
  const keys: (string | number)[] = Array.isArray(v) ? v.map((_, i) => i) : Object.keys(v);
  return keys.flatMap((k) => [[...at, k], ...paths((v as Record<string | number, Json>)[k] as Json, [...at, k])]);
}
function get(v: Json, p: Path): Json {
  return p.reduce<Json>((o, k) => (o as Record<string | number, Json>)[k] as Json, v);
}
function set(v: Json, p: Path, value: Json | undefined): void {
  const parent = get(v, p.slice(0, -1)) as Record<string | number, Json>;
  const k = p[p.length - 1] as string | number;
  if (value === undefined) {
    if (Array.isArray(parent)) parent.splice(Number(k), 1);
    else delete parent[k];
  } else parent[k] = value;
}

const WRONG_TYPES: readonly Json[] = [null, true, false, 'str', '', 0, -1, 1.5, [], {}, [1, 2], { a: 1 }, '1e999', 'NaN', '\u0000'];
const HUGE_TOKENS = ['1e308', '-1e308', '1e400', '-1e400', '9007199254740993', '1e-320', '-0', '123456789012345678901234567890', '0.1e1', '1E2'];
const NAN_TOKENS = ['NaN', 'Infinity', '-Infinity', 'nan', 'undefined', '0x10', '.5', '+1', '01'];
const INSERTS = ['"', '{', '}', '[', ']', ',', ':', '\\', '\u0000', '\u00ff', 'é', ' ', '\n', 'null', '"x":1,', '\ud800'];
const BAD_DIGESTS = ['0'.repeat(64), 'A'.repeat(64), 'g'.repeat(64), '0'.repeat(63), '0'.repeat(65), '', 'sha256:00', ' '.repeat(64)];
const BAD_REFS = ['../field.onnx', '\\\\evil.example\\x', ' https://evil.example/f', 'ht\ttps://evil.example/f', '%2e%2e/f', '/f', 'f?x', 'target.png', 'model.json'];

function flip(bytes: Uint8Array, r: ReturnType<typeof rng>): Uint8Array {
  const out = bytes.slice();
  for (let n = 1 + r.int(4); n > 0; n--) {
    const i = r.int(out.length);
    out[i] = (out[i] ?? 0) ^ (1 << r.int(8));
  }
  return out;
}
const splice = (bytes: Uint8Array, at: number, remove: number, insert: Uint8Array = new Uint8Array(0)): Uint8Array =>
  new Uint8Array([...bytes.subarray(0, at), ...insert, ...bytes.subarray(at + remove)]);
/** model.json whose digest names `onnx`, so a mutated field.onnx reaches the graph check. */
const bound = (onnx: Uint8Array): Uint8Array => {
  const d = doc();
  (d['files'] as { [k: string]: Json })['onnx_sha256'] = sha256Hex(onnx);
  return enc(JSON.stringify(d, null, 1));
};
/** A number token of the text (outside the base64 strings), by position. */
function numberTokens(text: string): [number, number][] {
  const out: [number, number][] = [];
  for (const m of text.matchAll(/(?<=[:[,]\s*)-?\d+(\.\d+)?([eE][+-]?\d+)?(?=\s*[,\]}])/g)) out.push([m.index, m[0].length]);
  return out;
}

function cases(): Case[] {
  const r = rng(SEED);
  const out: Case[] = [];
  const add = (title: string, json: Uint8Array | string, onnx: Uint8Array = ONNX): void => {
    out.push({ title, json: typeof json === 'string' ? enc(json) : json, onnx });
  };
  const json = enc(JSON_TEXT);
  const leafPaths = paths(doc());
  const numbers = numberTokens(JSON_TEXT);
  for (let i = 0; i < 60; i++) add(`json byte flips ${i}`, flip(json, r));
  for (let i = 0; i < 30; i++) add(`json byte flips in the header ${i}`, concatText(flip(json.subarray(0, 400), r), json.subarray(400)));
  for (let i = 0; i < 40; i++) add(`json truncated ${i}`, json.subarray(0, r.int(json.length)));
  for (let i = 0; i < 40; i++) add(`json insert ${i}`, splice(json, r.int(json.length), 0, enc(r.pick(INSERTS))));
  for (let i = 0; i < 30; i++) add(`json delete ${i}`, splice(json, r.int(json.length), 1 + r.int(16)));
  for (let i = 0; i < 50; i++) {
    const d = doc();
    const [a, b] = [r.pick(leafPaths), r.pick(leafPaths)];
    const [va, vb] = [get(d, a), get(d, b)];
    const nested = a.length !== b.length ? a.join('.').startsWith(b.join('.')) || b.join('.').startsWith(a.join('.')) : a.join('.') === b.join('.');
    if (nested) continue;
    set(d, a, structuredClone(vb));
    set(d, b, structuredClone(va));
    add(`json swap ${a.join('.')} <-> ${b.join('.')}`, JSON.stringify(d));
  }
  for (let i = 0; i < 60; i++) {
    const d = doc();
    const p = r.pick(leafPaths);
    set(d, p, structuredClone(r.pick(WRONG_TYPES)));
    add(`json wrong type at ${p.join('.')}`, JSON.stringify(d));
  }
  for (let i = 0; i < 20; i++) {
    const d = doc();
    const p = r.pick(leafPaths);
    set(d, p, undefined);
    add(`json without ${p.join('.')}`, JSON.stringify(d));
  }
  for (let i = 0; i < 40; i++) {
    const [at, len] = r.pick(numbers);
    add(`json huge number ${i}`, JSON_TEXT.slice(0, at) + r.pick(HUGE_TOKENS) + JSON_TEXT.slice(at + len));
  }
  for (let i = 0; i < 30; i++) {
    const [at, len] = r.pick(numbers);
    add(`json NaN token ${i}`, JSON_TEXT.slice(0, at) + r.pick(NAN_TOKENS) + JSON_TEXT.slice(at + len));
  }
  for (const key of ['channels', 'hidden', 'noise_level', 'version', 'files', 'weights', 'laplacian_split']) {
    // A duplicate key: JSON.parse keeps the last one.
    add(`json duplicate ${key} last`, `${JSON_TEXT.trimEnd().slice(0, -1)}, "${key}": ${JSON.stringify(r.pick(WRONG_TYPES))}}`);
    add(`json duplicate ${key} first`, `{"${key}": 13, ${JSON_TEXT.trimStart().slice(1)}`);
  }
  for (const digest of BAD_DIGESTS) {
    const d = doc();
    (d['files'] as { [k: string]: Json })['onnx_sha256'] = digest;
    add(`digest ${JSON.stringify(digest)}`, JSON.stringify(d));
  }
  for (const ref of BAD_REFS) {
    const d = doc();
    (d['files'] as { [k: string]: Json })['onnx'] = ref;
    add(`files.onnx ${JSON.stringify(ref)}`, JSON.stringify(d));
  }
  for (const solver of ['rk5', 'RK4', 'Euler', 'heun2', 'dopri5', '', 7]) {
    const d = doc();
    (d['training'] as { [k: string]: Json })['solver'] = solver;
    add(`training.solver ${JSON.stringify(solver)}`, JSON.stringify(d));
  }
  for (let i = 0; i < 60; i++) {
    const m = flip(ONNX, r);
    add(`onnx byte flips ${i} (digest updated)`, bound(m), m);
  }
  for (let i = 0; i < 20; i++) add(`onnx byte flips ${i} (old digest)`, json, flip(ONNX, r));
  for (let i = 0; i < 30; i++) {
    const m = ONNX.subarray(0, r.int(ONNX.length));
    add(`onnx truncated ${i}`, bound(m), m);
  }
  for (let i = 0; i < 30; i++) {
    const m = splice(
      ONNX,
      r.int(ONNX.length),
      r.int(3),
      Uint8Array.from({ length: r.int(6) }, () => r.int(256)),
    );
    add(`onnx insert/delete ${i}`, bound(m), m);
  }
  // Flips inside the names the check skips (producer, graph name): these pass, and must still compute model.json's field.
  for (const name of ['nca_lab', 'noise_nca_field']) {
    const at = Buffer.from(ONNX).indexOf(name);
    for (let i = 0; i < 6; i++) {
      const m = ONNX.slice();
      const j = at + r.int(name.length);
      m[j] = (m[j] ?? 0) ^ (1 << r.int(5));
      add(`onnx flip in ${name} ${i}`, bound(m), m);
    }
  }
  add("another model's field.onnx (digest updated)", bound(OTHER_ONNX), OTHER_ONNX);
  add('field.onnx of model.json bytes', bound(json), json);
  add('the shipped model itself', json);
  return out;
}

function concatText(a: Uint8Array, b: Uint8Array): Uint8Array {
  const out = new Uint8Array(a.length + b.length);
  out.set(a);
  out.set(b, a.length);
  return out;
}

/** What a loaded model must satisfy: docs/model-format.md's rules, independently of the loader's code. */
function validate(m: NcaModel, loaded: LoadedModel): void {
  expect(Number.isInteger(m.channels) && m.channels >= MODEL_LIMITS.minChannels && m.channels <= MODEL_LIMITS.maxChannels).toBe(true);
  expect(Number.isInteger(m.hidden) && m.hidden >= MODEL_LIMITS.minHidden && m.hidden <= MODEL_LIMITS.maxHidden).toBe(true);
  expect(m.noiseLevel > 0 && m.noiseLevel <= MODEL_LIMITS.maxNoiseLevel).toBe(true);
  expect(Object.keys(LAPLACIAN_SPLITS)).toContain(m.laplacianSplit);
  expect([m.w1.length, m.b1.length, m.w2.length]).toEqual([m.hidden * 4 * m.channels, m.hidden, m.channels * m.hidden]);
  for (const w of [m.w1, m.b1, m.w2]) expect(w.every(Number.isFinite)).toBe(true);
  expect(m.training?.solver === undefined || isSolverName(m.training.solver)).toBe(true);
  for (const ref of [m.files.onnx, m.files.thumbnail]) if (ref !== undefined) checkFileRef(ref, 'files');
  if (m.files.onnx !== undefined) {
    expect(loaded.onnx).toBeDefined();
    expect(sha256Hex(loaded.onnx ?? new Uint8Array(0))).toBe(m.files.onnxSha256);
  }
}

describe('fuzzed model files through loadModel', () => {
  let server: TestServer;
  const ort: OrtField[] = [];
  beforeAll(async () => {
    server = await startServer();
  });
  afterAll(async () => {
    for (const f of ort) await f.release();
    await server.close();
  });

  /** field.onnx through onnxruntime vs the plain-loop reference of model.json's field, once per distinct pair. */
  const consistent = new Map<string, number>();
  async function fieldError(m: NcaModel, onnx: Uint8Array): Promise<number> {
    const key = `${sha256Hex(onnx)} ${sha256Hex(new Uint8Array(m.w1.buffer))} ${sha256Hex(new Uint8Array(m.b1.buffer))} ${sha256Hex(new Uint8Array(m.w2.buffer))} ${m.laplacianSplit}`;
    const hit = consistent.get(key);
    if (hit !== undefined) return hit;
    const [h, w] = [8, 10];
    const s = seededState(1, m.channels, h, w, m.noiseLevel);
    const f = await OrtField.create(onnx, m.channels, h, w);
    ort.push(f);
    const out = new Float32Array(s.length);
    await f.evaluate(s, out);
    const one = Float32Array.of(1);
    const err = maxAbsDiff(out, referenceField(m, s, h, w, one, one));
    consistent.set(key, err);
    return err;
  }

  it('at least 500 seeded cases: each loads a valid, consistent model or throws a typed error', async () => {
    const all = cases();
    expect(all.length).toBeGreaterThanOrEqual(500);
    const outcomes = new Map<string, number>();
    let loadedOnnx = 0;
    for (const [i, c] of all.entries()) {
      server.serve(`/c${i}/model.json`, c.json);
      server.serve(`/c${i}/field.onnx`, c.onnx);
      let timer: ReturnType<typeof setTimeout> | undefined;
      const hang = new Promise<never>((_, reject) => {
        timer = setTimeout(() => reject(new Error(`${c.title}: no answer in ${PER_CASE_MS} ms`)), PER_CASE_MS);
      });
      let result: LoadedModel | unknown;
      try {
        result = await Promise.race([loadModel(`${server.origin}/c${i}/model.json`), hang]);
      } catch (e) {
        result = e;
      } finally {
        clearTimeout(timer);
      }
      if (result instanceof Error) {
        // One of the runtime's own classes, a subclass of NcaError: never a raw TypeError / RangeError / SyntaxError.
        expect(result instanceof NcaError && result.constructor !== NcaError, `${c.title}: ${result.name}: ${result.message}`).toBe(true);
        expect(result.message.length, c.title).toBeGreaterThan(0);
        outcomes.set(result.name, (outcomes.get(result.name) ?? 0) + 1);
        continue;
      }
      const loaded = result as LoadedModel;
      validate(loaded.model, loaded);
      if (loaded.onnx) {
        checkFieldOnnx(loaded.onnx, loaded.model);
        expect(await fieldError(loaded.model, loaded.onnx), c.title).toBeLessThan(1e-5);
        loadedOnnx++;
      }
      outcomes.set('loaded', (outcomes.get('loaded') ?? 0) + 1);
    }
    // The corpus reaches every layer: parse, types, ranges, base64, references, digest, graph.
    for (const name of ['loaded', 'ModelFormatError', 'ModelTypeError', 'ModelRangeError', 'ModelDataError', 'FileReferenceError', 'OnnxDigestError', 'OnnxGraphError']) {
      expect(outcomes.get(name) ?? 0, `${name} in ${JSON.stringify([...outcomes])}`).toBeGreaterThan(0);
    }
    // Some mutated field.onnx files pass (cosmetic bytes); each was run and matched model.json's field.
    expect(consistent.size).toBeGreaterThan(1);
    expect(loadedOnnx).toBeGreaterThan(0);
  }, 60_000);
});
