import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import { ModelDataError, ModelFormatError, ModelRangeError, ModelShapeError, ModelTypeError, NonFiniteWeightError, UnsupportedVersionError } from '../../src/errors.js';
import { decodeBase64, encodeFloat32 } from '../../src/model/base64.js';
import { LAPLACIAN_SPLITS, MODEL_LIMITS, parseModel, parseModelText } from '../../src/model/model.js';
import { FIXTURES } from './helpers/fixtures.js';

const text = readFileSync(join(FIXTURES, 'golden', 'model.json'), 'utf8');
type Doc = Record<string, unknown> & { weights: Record<string, Record<string, unknown>>; training: Record<string, unknown> };
const fresh = (): Doc => JSON.parse(text) as Doc;

/** Parses a mutated copy of the golden model.json and returns what it threw. */
function failure(mutate: (d: Doc) => void): ModelFormatError {
  const d = fresh();
  mutate(d);
  try {
    parseModel(d);
  } catch (e) {
    if (e instanceof ModelFormatError) return e;
    throw e;
  }
  throw new Error('expected the model to be rejected');
}

describe('model.json loader', () => {
  it("accepts the exporter's golden model", () => {
    const m = parseModelText(text);
    expect(m.channels).toBe(12);
    expect(m.hidden).toBe(96);
    expect(m.w1).toHaveLength(96 * 48);
    expect(m.b1).toHaveLength(96);
    expect(m.w2).toHaveLength(12 * 96);
    expect(m.files.onnx).toBe('field.onnx');
    expect([...m.w2].some((v) => v !== 0)).toBe(true);
  });

  it('reads laplacian_split, and takes a file without it as the separable split', () => {
    expect(parseModelText(text).laplacianSplit).toBe('separable');
    const d = fresh();
    d['laplacian_split'] = 'noise-nca';
    expect(parseModel(d).laplacianSplit).toBe('noise-nca');
    delete d['laplacian_split'];
    expect(parseModel(d).laplacianSplit).toBe('separable');
  });

  it('has Laplacian splits that sum to the isotropic kernel, in the mirror-symmetric form the WGSL kernel assumes', () => {
    for (const [name, k] of Object.entries(LAPLACIAN_SPLITS)) {
      const sum = k.map((v, i) => v + (k[3 * (i % 3) + Math.floor(i / 3)] ?? 0));
      expect(sum, name).toEqual([1, 2, 1, 2, -12, 2, 1, 2, 1]);
      expect([k[2], k[6], k[8], k[7], k[5]], name).toEqual([k[0], k[0], k[0], k[1], k[3]]);
    }
  });

  it('accepts an imported checkpoint with null iterations and final_loss', () => {
    const d = fresh();
    d.training = { source: 'import', solver: 'rk4', dt: 1, iterations: null, final_loss: null };
    expect(parseModel(d).training?.iterations).toBeNull();
  });

  const cases: [string, (d: Doc) => void, new (...args: never[]) => ModelFormatError, string][] = [
    ['wrong format name', (d) => (d['format'] = 'nca'), UnsupportedVersionError, 'format'],
    ['unknown version', (d) => (d['version'] = 2), UnsupportedVersionError, 'version'],
    ['version as a string', (d) => (d['version'] = '1'), UnsupportedVersionError, 'version'],
    ['channels not an integer', (d) => (d['channels'] = 12.5), ModelTypeError, 'channels'],
    ['channels as a string', (d) => (d['channels'] = '12'), ModelTypeError, 'channels'],
    ['channels above the cap', (d) => (d['channels'] = MODEL_LIMITS.maxChannels + 1), ModelRangeError, 'channels'],
    ['hidden above the cap', (d) => (d['hidden'] = MODEL_LIMITS.maxHidden + 1), ModelRangeError, 'hidden'],
    ['hidden missing', (d) => delete d['hidden'], ModelTypeError, 'hidden'],
    ['filters reordered', (d) => (d['filters'] = ['identity', 'sobel_y', 'sobel_x', 'laplacian']), ModelFormatError, 'filters'],
    ['laplacian_split unknown', (d) => (d['laplacian_split'] = 'official'), ModelFormatError, 'laplacian_split'],
    ['laplacian_split inherited from Object', (d) => (d['laplacian_split'] = 'toString'), ModelFormatError, 'laplacian_split'],
    ['laplacian_split not a string', (d) => (d['laplacian_split'] = 1), ModelTypeError, 'laplacian_split'],
    ['noise_level zero', (d) => (d['noise_level'] = 0), ModelRangeError, 'noise_level'],
    ['noise_level as a string', (d) => (d['noise_level'] = '1'), ModelTypeError, 'noise_level'],
    ['name too long', (d) => (d['name'] = 'x'.repeat(MODEL_LIMITS.maxNameChars + 1)), ModelRangeError, 'name'],
    ['weights missing', (d) => delete (d as Record<string, unknown>)['weights'], ModelTypeError, 'weights'],
    ['unknown encoding', (d) => (d.weights['encoding'] = 'base64-float16-le' as never), UnsupportedVersionError, 'weights.encoding'],
    ['w1 shape transposed', (d) => ((d.weights['w1'] as Record<string, unknown>)['shape'] = [48, 96]), ModelShapeError, 'weights.w1.shape'],
    ['b1 shape of the wrong rank', (d) => ((d.weights['b1'] as Record<string, unknown>)['shape'] = [96, 1]), ModelShapeError, 'weights.b1.shape'],
    ['w2 shape entry not a number', (d) => ((d.weights['w2'] as Record<string, unknown>)['shape'] = [12, '96']), ModelTypeError, 'weights.w2.shape[1]'],
    [
      'b1 truncated by one quartet',
      (d) => {
        const t = d.weights['b1'] as Record<string, string>;
        t['data'] = (t['data'] ?? '').slice(0, -4);
      },
      ModelDataError,
      'weights.b1.data',
    ],
    [
      'b1 truncated mid-quartet',
      (d) => {
        const t = d.weights['b1'] as Record<string, string>;
        t['data'] = (t['data'] ?? '').slice(0, -1);
      },
      ModelDataError,
      'weights.b1.data',
    ],
    [
      'w1 with a non-base64 character',
      (d) => {
        const t = d.weights['w1'] as Record<string, string>;
        t['data'] = `*${(t['data'] ?? '').slice(1)}`;
      },
      ModelDataError,
      'weights.w1.data',
    ],
    [
      'w2 longer than its shape allows',
      (d) => {
        const t = d.weights['w2'] as Record<string, string>;
        t['data'] = `${t['data'] ?? ''}AAAAAAAA`;
      },
      ModelRangeError,
      'weights.w2.data',
    ],
    ['w2 data as a number', (d) => ((d.weights['w2'] as Record<string, unknown>)['data'] = 7), ModelTypeError, 'weights.w2.data'],
    ['onnx path absolute', (d) => (d['files'] = { onnx: '/etc/passwd' }), ModelFormatError, 'files.onnx'],
    ['onnx path a URL', (d) => (d['files'] = { onnx: 'https://example.invalid/field.onnx' }), ModelFormatError, 'files.onnx'],
    ['training.iterations as a string', (d) => (d.training['iterations'] = 'many'), ModelTypeError, 'training.iterations'],
    ['training.source missing', (d) => delete d.training['source'], ModelTypeError, 'training.source'],
  ];

  it.each(cases)('rejects %s', (_title, mutate, errorClass, field) => {
    const e = failure(mutate);
    expect(e).toBeInstanceOf(errorClass);
    expect(e.field).toBe(field);
    expect(e.message).toContain(field);
  });

  it('rejects a non-finite weight and says which value', () => {
    const e = failure((d) => {
      const values = new Float32Array(12 * 96).fill(0.25);
      values[5] = Number.NaN;
      (d.weights['w2'] as Record<string, unknown>)['data'] = encodeFloat32(values);
    });
    expect(e).toBeInstanceOf(NonFiniteWeightError);
    expect(e.field).toBe('weights.w2.data');
    expect((e as NonFiniteWeightError).index).toBe(5);
  });

  it('rejects invalid JSON, a non-object and oversized text before parsing', () => {
    expect(() => parseModelText('{"format":')).toThrow(ModelFormatError);
    expect(() => parseModel([1, 2])).toThrow(ModelTypeError);
    expect(() => parseModelText(' '.repeat(MODEL_LIMITS.maxJsonChars + 1))).toThrow(ModelRangeError);
  });
});

describe('strict base64', () => {
  it("round-trips float32 and matches Node's decoder", () => {
    const v = new Float32Array([0, -1.5, 3.25e-7, 65504, -0]);
    const s = encodeFloat32(v);
    expect(s).toBe(Buffer.from(v.buffer).toString('base64'));
    expect([...decodeBase64(s, 'x')]).toEqual([...Buffer.from(s, 'base64')]);
  });

  it('refuses missing padding and padding in the middle', () => {
    expect(() => decodeBase64('AAA', 'x')).toThrow(ModelDataError);
    expect(() => decodeBase64('AA==AAAA', 'x')).toThrow(ModelDataError);
  });
});
