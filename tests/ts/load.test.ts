import { existsSync, readdirSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { FileTooLargeError, ModelFetchError, ModelFormatError, OnnxDigestError, OnnxGraphError } from '../../src/errors.js';
import { loadModel } from '../../src/load/load.js';
import { sha256Hex } from '../../src/load/onnx-digest.js';
import { encodeFloat32 } from '../../src/model/base64.js';
import { MODEL_LIMITS, type NcaModel, parseModelText } from '../../src/model/model.js';
import { FIXTURES, maxAbsDiff, sameBits } from './helpers/fixtures.js';
import { startServer, type TestServer } from './helpers/http-server.js';
import { referenceField } from './helpers/reference.js';

// loadModel over a real HTTP server: field.onnx is bound to model.json by files.onnx_sha256
// and checked to be the field graph of model.json's weights, every file is
// read under its cap (part 4), and an unknown training solver is refused at load (part 11).

const ROOT = join(import.meta.dirname, '..', '..');
type Doc = Record<string, unknown> & { files: Record<string, string>; hidden: number; weights: Record<string, { shape: number[]; data: string }> };

const withoutWeights = ({ w1: _w1, b1: _b1, w2: _w2, ...rest }: NcaModel): Omit<NcaModel, 'w1' | 'b1' | 'w2'> => rest;

/** Every model folder of the repository: the shipped models and the test fixtures. */
function modelFolders(): string[] {
  const under = (dir: string): string[] =>
    existsSync(join(ROOT, dir))
      ? readdirSync(join(ROOT, dir))
          .filter((d) => existsSync(join(ROOT, dir, d, 'model.json')))
          .map((d) => `${dir}/${d}`)
      : [];
  return [...under('public/models'), ...under('public/models/replicates'), ...under('tests/fixtures'), ...under('tests/e2e/fixtures/models')];
}

describe('loadModel', () => {
  let server: TestServer;
  const golden = readFileSync(join(FIXTURES, 'golden', 'model.json'), 'utf8');
  const goldenOnnx = new Uint8Array(readFileSync(join(FIXTURES, 'golden', 'field.onnx')));
  const doc = (): Doc => JSON.parse(golden) as Doc;
  /** Serves a model folder at /<name>/ and returns its model.json URL. */
  const serveModel = (name: string, json: string | Doc, onnx: Uint8Array = goldenOnnx): string => {
    server.serve(`/${name}/model.json`, typeof json === 'string' ? json : JSON.stringify(json));
    server.serve(`/${name}/field.onnx`, onnx);
    return `${server.origin}/${name}/model.json`;
  };
  const failure = async (url: string): Promise<unknown> =>
    loadModel(url).then(
      () => new Error(`${url} loaded`),
      (e: unknown) => e,
    );

  beforeAll(async () => {
    server = await startServer();
  });
  afterAll(() => server.close());

  it('loads every model folder of the repository, model.json and field.onnx only', async () => {
    const folders = modelFolders();
    expect(folders.length).toBeGreaterThanOrEqual(15);
    for (const [i, folder] of folders.entries()) {
      const text = readFileSync(join(ROOT, folder, 'model.json'), 'utf8');
      const onnx = new Uint8Array(readFileSync(join(ROOT, folder, 'field.onnx')));
      const before = server.requested.length;
      const loaded = await loadModel(serveModel(`f${i}`, text, onnx));
      const want = parseModelText(text);
      // The weights bit for bit (toEqual walks typed arrays element by element, slowly).
      expect(withoutWeights(loaded.model), folder).toEqual(withoutWeights(want));
      for (const k of ['w1', 'b1', 'w2'] as const) expect(sameBits(loaded.model[k], want[k]), `${folder} ${k}`).toBe(true);
      expect(Buffer.from(loaded.onnx ?? []).equals(Buffer.from(onnx)), folder).toBe(true);
      expect(server.requested.slice(before)).toEqual([`/f${i}/model.json`, `/f${i}/field.onnx`]);
    }
  });

  it('a field.onnx that is not the one model.json records is an OnnxDigestError naming files.onnx_sha256', async () => {
    const d = doc();
    d.files['onnx_sha256'] = '0'.repeat(64);
    const e = await failure(serveModel('digest', d));
    expect(e).toBeInstanceOf(OnnxDigestError);
    expect((e as OnnxDigestError).field).toBe('files.onnx_sha256');
    expect((e as OnnxDigestError).actual).toBe(sha256Hex(goldenOnnx));
  });

  it("another model's field.onnx, digest and all, is an OnnxGraphError: model.json is the source of truth", async () => {
    const other = new Uint8Array(readFileSync(join(ROOT, 'tests/e2e/fixtures/models/dotted_0201-rk4/field.onnx')));
    const d = doc();
    d.files['onnx_sha256'] = sha256Hex(other);
    const e = await failure(serveModel('swapped', d, other));
    expect(e).toBeInstanceOf(OnnxGraphError);
    expect((e as OnnxGraphError).field).toBe('files.onnx');
    expect(String(e)).toMatch(/initializer w1: element 0 differs from weights\.w1/);
  });

  it('a field.onnx from before the angle input, digest and all, is an OnnxGraphError that names the migration', async () => {
    const old = new Uint8Array(readFileSync(join(import.meta.dirname, 'fixtures', 'pre-angle-field.onnx')));
    const d = doc();
    d.files['onnx_sha256'] = sha256Hex(old);
    const e = await failure(serveModel('pre-angle', d, old));
    expect(e).toBeInstanceOf(OnnxGraphError);
    expect((e as OnnxGraphError).message).toBe(
      'files.onnx: field.onnx predates the perception angle: its inputs are state, inv_dx, inv_dy, and the field graph now also takes angle; rebuild it with scripts/migrate-models.sh',
    );
  });

  it('the noise-nca split with the separable field.onnx is an OnnxGraphError on the stencils', async () => {
    const d = doc();
    d['laplacian_split'] = 'noise-nca';
    await expect(loadModel(serveModel('split', d))).rejects.toThrow(/initializer stencils: element \d+ differs from laplacian_split/);
  });

  it('another hidden size is an OnnxGraphError on the shapes, at load', async () => {
    const d = doc();
    const h = d.hidden - 1;
    const c = 12;
    const w1 = new Float32Array(h * 4 * c).fill(0.01);
    d.hidden = h;
    d.weights['w1'] = { shape: [h, 4 * c], data: encodeFloat32(w1) };
    d.weights['b1'] = { shape: [h], data: encodeFloat32(new Float32Array(h)) };
    d.weights['w2'] = { shape: [c, h], data: encodeFloat32(new Float32Array(c * h)) };
    const e = await failure(serveModel('hidden', d));
    expect(e).toBeInstanceOf(OnnxGraphError);
    expect((e as OnnxGraphError).message).toBe("files.onnx: initializer w1 has shape [96,60,1,1], expected [95,60,1,1] (from model.json's channels and hidden)");
  });

  it('a model.json listing field.onnx without its digest is refused before field.onnx is fetched', async () => {
    const d = doc();
    delete d.files['onnx_sha256'];
    const url = serveModel('nodigest', d);
    const before = server.requested.length;
    const e = await failure(url);
    expect(e).toBeInstanceOf(ModelFormatError);
    expect((e as ModelFormatError).field).toBe('files.onnx_sha256');
    expect(server.requested.slice(before)).toEqual(['/nodigest/model.json']);
  });

  it('an unknown training solver is a typed error at load, not Euler', async () => {
    for (const solver of ['rk5', 'RK4', 'euler ', '']) {
      const d = doc();
      (d['training'] as Record<string, unknown>)['solver'] = solver;
      const e = await failure(serveModel(`solver${solver.trim()}`, d));
      expect(e, solver).toBeInstanceOf(ModelFormatError);
      expect((e as ModelFormatError).field).toBe('training.solver');
    }
  });

  it('model.json and field.onnx over their caps are FileTooLargeErrors naming the URL and the cap', async () => {
    server.serve('/big/model.json', new Uint8Array(MODEL_LIMITS.maxJsonBytes + 1).fill(32));
    const e = (await failure(`${server.origin}/big/model.json`)) as FileTooLargeError;
    expect(e).toBeInstanceOf(FileTooLargeError);
    expect([e.url, e.cap]).toEqual([`${server.origin}/big/model.json`, MODEL_LIMITS.maxJsonBytes]);
    const url = serveModel('bigonnx', golden, new Uint8Array(MODEL_LIMITS.maxOnnxBytes + 1));
    const o = (await failure(url)) as FileTooLargeError;
    expect(o).toBeInstanceOf(FileTooLargeError);
    expect([o.url, o.cap]).toEqual([`${server.origin}/bigonnx/field.onnx`, MODEL_LIMITS.maxOnnxBytes]);
  });

  it('invalid UTF-8, a missing file and a missing field.onnx are typed errors', async () => {
    server.serve('/utf8/model.json', Uint8Array.from([0x7b, 0xff, 0x7d]));
    const u = (await failure(`${server.origin}/utf8/model.json`)) as ModelFormatError;
    expect([u instanceof ModelFormatError, u.field]).toEqual([true, 'model.json']);
    expect(await failure(`${server.origin}/nothing/model.json`)).toBeInstanceOf(ModelFetchError);
    // Node has no page URL to resolve a relative one against: a typed error, not a TypeError.
    expect(await failure('models/x/model.json')).toBeInstanceOf(ModelFetchError);
    server.serve('/noonnx/model.json', golden);
    const n = (await failure(`${server.origin}/noonnx/model.json`)) as ModelFetchError;
    expect([n instanceof ModelFetchError, n.status, n.url]).toEqual([true, 404, `${server.origin}/noonnx/field.onnx`]);
  });

  it("a loaded model runs on the CPU engine, its field.onnx equal to the plain-loop reference of model.json's weights", async () => {
    const loaded = await loadModel(serveModel('run', golden));
    const { model } = loaded;
    const e = await CpuEngine.create(model, loaded.onnx ?? new Uint8Array(0), { width: 12, height: 10, seed: 3 });
    try {
      const s = await e.readState();
      const one = Float32Array.of(1);
      const ref = referenceField(model, s, 10, 12, one, one);
      await e.step(1);
      const next = await e.readState();
      // One Euler step at dt 1: s + f(s).
      const f = next.map((v, i) => v - (s[i] ?? 0));
      expect(maxAbsDiff(f, ref)).toBeLessThan(1e-4);
    } finally {
      e.destroy();
    }
  });
});
