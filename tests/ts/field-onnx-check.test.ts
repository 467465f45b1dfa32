import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import type * as Ort from 'onnxruntime-web/wasm';
import { afterAll, describe, expect, it } from 'vitest';
import { loadOrt, OrtField } from '../../src/cpu/ort-field.js';
import { seededState } from '../../src/engine/noise.js';
import { OnnxGraphError } from '../../src/errors.js';
import { checkFieldOnnx } from '../../src/onnx/field-onnx-check.js';
import { BYTES, FIXED32, readFields, text, type WireField } from '../../src/onnx/protobuf.js';
import { FIXTURES, loadGolden, maxAbsDiff, sameBits } from './helpers/fixtures.js';
import { append, concat, encodeField, field, rewrite } from './helpers/protobuf-writer.js';

// field.onnx against model.json (src/onnx/field-onnx-check.ts), on variants of the exported
// golden field.onnx built field by field: every change that alters what onnxruntime computes,
// or makes it read anything but the file, is refused; re-encodings that protobuf allows and
// that compute the same field pass, and onnxruntime gives the same values for them.

const golden = loadGolden();
const ONNX = new Uint8Array(readFileSync(join(FIXTURES, 'golden', 'field.onnx')));
// The golden field.onnx as exported before the angle input (tests/ts/fixtures/README.md).
const PRE_ANGLE = new Uint8Array(readFileSync(join(import.meta.dirname, 'fixtures', 'pre-angle-field.onnx')));
const { model } = golden;

// onnx.proto field numbers.
const M = { ir: 1, graph: 7, opset: 8, trainingInfo: 20, functions: 25 } as const;
const G = { node: 1, initializer: 5, input: 11, output: 12, valueInfo: 13, sparse: 15 } as const;
const N = { input: 1, output: 2, name: 3, opType: 4, attribute: 5, domain: 7 } as const;
const T = { dims: 1, dataType: 2, floatData: 4, int64Data: 7, name: 8, rawData: 9, location: 14 } as const;

const fieldsOf = (buf: Uint8Array): WireField[] => readFields(buf, 'test');
const nameOf = (msg: Uint8Array, no: number): string => {
  const f = fieldsOf(msg).find((x) => x.no === no);
  return f ? text(f, 'test') : '';
};
/** Edits the message of each graph node whose op_type is `op` (the `which`-th of them only, when given). */
const editNodes = (op: string, edit: (node: Uint8Array) => Uint8Array, which?: number): Uint8Array => {
  let seen = 0;
  return rewrite(ONNX, [M.graph, G.node], (f) => {
    if (nameOf(f.bytes, N.opType) !== op) return [encodeField(f)];
    const mine = which === undefined || seen === which;
    seen++;
    return [field(G.node, mine ? edit(f.bytes) : f.bytes)];
  });
};
/** Edits the initializer called `name`. */
const editInit = (name: string, edit: (tensor: Uint8Array) => Uint8Array): Uint8Array =>
  rewrite(ONNX, [M.graph, G.initializer], (f) => [field(G.initializer, nameOf(f.bytes, T.name) === name ? edit(f.bytes) : f.bytes)]);
/** A tensor with its raw_data replaced by `fields` (float_data or int64_data encodings). */
const reencode = (tensor: Uint8Array, fields: (raw: Uint8Array) => Uint8Array[]): Uint8Array =>
  concat(fieldsOf(tensor).flatMap((f) => (f.no === T.rawData ? fields(f.bytes) : [encodeField(f)])));
const intAttr = (name: string, v: number): Uint8Array => concat([field(1, name), field(20, 2), field(3, v)]);
const replaceAttr = (node: Uint8Array, attr: Uint8Array): Uint8Array =>
  concat([
    ...fieldsOf(node)
      .filter((f) => f.no !== N.attribute)
      .map(encodeField),
    field(N.attribute, attr),
  ]);
const dim = (v: number): Uint8Array => field(1, field(1, v));
const valueInfo = (name: string): Uint8Array => concat([field(1, name), field(2, field(1, concat([field(1, 1), field(2, concat([dim(1), dim(12), dim(8), dim(8)]))])))]);
/** The packed varints of int64 values. */
const packedInt64 = (raw: Uint8Array): Uint8Array => {
  const view = new DataView(raw.buffer, raw.byteOffset, raw.byteLength);
  const parts: Uint8Array[] = [];
  for (let i = 0; i < raw.length; i += 8) {
    let v = BigInt.asUintN(64, view.getBigInt64(i, true));
    const bytes: number[] = [];
    do {
      const b = Number(v & 0x7fn);
      v >>= 7n;
      bytes.push(v > 0n ? b | 0x80 : b);
    } while (v > 0n);
    parts.push(Uint8Array.from(bytes));
  }
  return concat(parts);
};

const REFUSED: readonly [string, () => Uint8Array, RegExp][] = [
  ['a fixed grid height on every input', () => rewrite(ONNX, [M.graph, G.input, 2, 1, 2, 1], (f, i) => [i === 2 ? dim(64) : encodeField(f)]), /input state has shape \[.*64.*\]/],
  [
    '13 channels in the state input',
    () => rewrite(ONNX, [M.graph, G.input, 2, 1, 2, 1], (f, i) => [i === 1 && f.bytes.length === 2 && f.bytes[1] === 12 ? dim(13) : encodeField(f)]),
    /input state has shape/,
  ],
  ['a float64 state', () => rewrite(ONNX, [M.graph, G.input, 2, 1, 1], () => [field(1, 11)]), /input state has element type 11/],
  ['an extra input', () => append(ONNX, [M.graph], [field(G.input, valueInfo('extra'))]), /graph inputs are/],
  ['the output renamed', () => rewrite(ONNX, [M.graph, G.output, 1], () => [field(1, 'ds2')]), /graph outputs are \["ds2"\]/],
  ['Relu replaced by Sigmoid', () => editNodes('Relu', (n) => concat(fieldsOf(n).map((f) => (f.no === N.opType ? field(N.opType, 'Sigmoid') : encodeField(f))))), /expected Relu/],
  ['Relu in another domain', () => editNodes('Relu', (n) => concat([n, field(N.domain, 'com.microsoft')])), /com\.microsoft/],
  [
    'an extra node',
    () => append(ONNX, [M.graph], [field(G.node, concat([field(N.input, 'ds'), field(N.output, 'ds_copy'), field(N.opType, 'Identity')]))]),
    /graph has 40 nodes, the field graph 39/,
  ],
  [
    'a node reading another input',
    () => editNodes('Relu', (n) => concat(fieldsOf(n).map((f) => (f.no === N.input ? field(N.input, 'perception') : encodeField(f))))),
    /\["perception"\] -> \["hidden"\]/,
  ],
  ['the scale concat on axis 3', () => editNodes('Concat', (n) => replaceAttr(n, intAttr('axis', 3)), 2), /attribute axis must be the int 2/],
  ['the graph from before the angle input', () => PRE_ANGLE, /predates the perception angle: its inputs are state, inv_dx, inv_dy.*scripts\/migrate-models\.sh/],
  [
    'an angle input with two channels',
    () => rewrite(ONNX, [M.graph, G.input], (f, i) => [field(G.input, i === 3 ? rewrite(f.bytes, [2, 1, 2, 1], (d, j) => [j === 1 ? dim(2) : encodeField(d)]) : f.bytes)]),
    /input angle has shape \["free",2,"free","free"\]/,
  ],
  ['the Sobel swap on axis 3', () => editNodes('Gather', (n) => replaceAttr(n, intAttr('axis', 3))), /node 30 \("Gather"\): attribute axis must be the int 2/],
  [
    'the Sobel swap left out (swap_index the identity)',
    () =>
      editInit('swap_index', (t) =>
        reencode(t, (raw) => [
          field(
            T.rawData,
            raw.map((b, i) => (i === 8 ? 1 : i === 16 ? 2 : b)),
          ),
        ]),
      ),
    /initializer swap_index: element 1 differs/,
  ],
  ['Sin replaced by Cos', () => editNodes('Sin', (n) => concat(fieldsOf(n).map((f) => (f.no === N.opType ? field(N.opType, 'Cos') : encodeField(f))))), /expected Sin/],
  [
    'the minus sign left out (Neg as Identity)',
    () => editNodes('Neg', (n) => concat(fieldsOf(n).map((f) => (f.no === N.opType ? field(N.opType, 'Identity') : encodeField(f))))),
    /expected Neg/,
  ],
  [
    'a depthwise conv of group 1',
    () =>
      editNodes(
        'Conv',
        (n) =>
          concat([
            ...fieldsOf(n)
              .filter((f) => f.no !== N.attribute || nameOf(f.bytes, 1) !== 'group')
              .map(encodeField),
            field(N.attribute, intAttr('group', 1)),
          ]),
        0,
      ),
    /attribute group must be the int 12/,
  ],
  [
    'a string attribute (auto_pad)',
    () => editNodes('Conv', (n) => concat([n, field(N.attribute, concat([field(1, 'auto_pad'), field(20, 3), field(4, 'SAME_UPPER')]))]), 0),
    /field 4 is not part of a field graph/,
  ],
  [
    'a subgraph attribute',
    () => editNodes('Relu', (n) => concat([n, field(N.attribute, concat([field(1, 'body'), field(20, 5), field(6, new Uint8Array(0))]))])),
    /field 6 is not part of a field graph/,
  ],
  [
    'int_max lowered',
    () => editInit('int_max', (t) => reencode(t, () => [field(T.rawData, Uint8Array.of(255, 255, 255, 255, 0, 0, 0, 0))])),
    /initializer int_max: element 0 differs/,
  ],
  ['axis_h pointing at W', () => editInit('axis_h', (t) => reencode(t, () => [field(T.rawData, Uint8Array.of(3, 0, 0, 0, 0, 0, 0, 0))])), /initializer axis_h/],
  [
    'one weight flipped',
    () =>
      editInit('w2', (t) =>
        reencode(t, (raw) => [
          field(
            T.rawData,
            raw.map((b, i) => (i === 40 ? b ^ 1 : b)),
          ),
        ]),
      ),
    /initializer w2: element 10 differs from weights\.w2/,
  ],
  ['w1 four bytes short', () => editInit('w1', (t) => reencode(t, (raw) => [field(T.rawData, raw.subarray(4))])), /holds \d+ bytes, dims/],
  ['both raw_data and float_data', () => editInit('b1', (t) => concat([t, field(T.floatData, new Uint8Array(4 * 96))])), /exactly one of raw_data/],
  ['external data', () => editInit('w1', (t) => concat([t, field(T.location, 1)])), /external data is not allowed/],
  ['an external_data entry', () => editInit('w1', (t) => concat([t, field(13, concat([field(1, 'location'), field(2, '/etc/passwd')]))])), /field 13 is not part of a field graph/],
  [
    'an int32 initializer',
    () => editInit('axis_w', (t) => concat(fieldsOf(t).map((f) => (f.no === T.dataType ? field(T.dataType, 6) : encodeField(f))))),
    /data type 6 is not float32 or int64/,
  ],
  [
    'a duplicate initializer',
    () => append(ONNX, [M.graph], [field(G.initializer, concat([field(T.dims, 1), field(T.dataType, 7), field(T.name, 'axis_h'), field(T.rawData, new Uint8Array(8))]))]),
    /appears twice/,
  ],
  ['a sparse initializer', () => append(ONNX, [M.graph], [field(G.sparse, new Uint8Array(0))]), /field 15 is not part of a field graph/],
  ['value_info', () => append(ONNX, [M.graph], [field(G.valueInfo, valueInfo('hidden'))]), /field 13 is not part of a field graph/],
  ['model functions', () => append(ONNX, [], [field(M.functions, concat([field(1, 'Relu'), field(2, 'custom')]))]), /field 25 is not part of a field graph/],
  ['training info', () => append(ONNX, [], [field(M.trainingInfo, new Uint8Array(0))]), /field 20 is not part of a field graph/],
  ['opset 17', () => rewrite(ONNX, [M.opset, 2], () => [field(2, 17)]), /opset imports \[":17"\]/],
  ['a second opset domain', () => append(ONNX, [], [field(M.opset, concat([field(1, 'com.microsoft'), field(2, 1)]))]), /opset imports/],
  ['ir_version 3', () => rewrite(ONNX, [M.ir], () => [field(M.ir, 3)]), /ir_version is 3, expected 8/],
  ['a second graph (protobuf would merge it)', () => append(ONNX, [], [field(M.graph, concat([field(G.node, concat([field(N.opType, 'Identity')]))]))]), /field 7 appears 2 times/],
  ['no graph', () => rewrite(ONNX, [M.graph], () => []), /no graph/],
  ['a truncated file', () => ONNX.subarray(0, ONNX.length - 7), /runs \d+ bytes past the end|truncated/],
  ['an 11-byte varint', () => concat([Uint8Array.of(8), new Uint8Array(10).fill(0x80), Uint8Array.of(1)]), /varint longer than 10 bytes/],
  ['a group wire type', () => concat([Uint8Array.of((99 << 3) | 3), ONNX]), /wire type 3/],
  ['field number 0', () => concat([Uint8Array.of(0, 0), ONNX]), /invalid field number/],
  [
    'not UTF-8 in a name',
    () => editInit('b1', (t) => concat(fieldsOf(t).map((f) => (f.no === T.name ? field(T.name, Uint8Array.of(0xff, 0xfe)) : encodeField(f))))),
    /not valid UTF-8/,
  ],
  ['an empty file', () => new Uint8Array(0), /no graph/],
];

const SAME: readonly [string, () => Uint8Array][] = [
  ['w1 as packed float_data', () => editInit('w1', (t) => reencode(t, (raw) => [field(T.floatData, raw)]))],
  [
    'w2 as unpacked float_data (one fixed32 field per value)',
    () =>
      editInit('w2', (t) =>
        reencode(t, (raw) => {
          const out: Uint8Array[] = [];
          for (let i = 0; i < raw.length; i += 4) out.push(concat([Uint8Array.of((T.floatData << 3) | FIXED32), raw.subarray(i, i + 4)]));
          return out;
        }),
      ),
  ],
  ['grouped_shape as packed int64_data (-1 is a 10-byte varint)', () => editInit('grouped_shape', (t) => reencode(t, (raw) => [field(T.int64Data, packedInt64(raw))]))],
  ['int_max as unpacked int64_data', () => editInit('int_max', (t) => reencode(t, (raw) => [concat([Uint8Array.of((T.int64Data << 3) | 0), packedInt64(raw)])]))],
  ['node names and doc strings', () => rewrite(ONNX, [M.graph, G.node], (f, i) => [field(G.node, concat([f.bytes, field(N.name, `n${i}`), field(6, 'why')]))])],
  [
    'another producer and graph name',
    () =>
      append(
        rewrite(ONNX, [2], () => [field(2, 'someone else')]),
        [M.graph],
        [field(2, 'renamed'), field(10, 'doc')],
      ),
  ],
];

describe('field.onnx is checked against model.json', () => {
  const fields: OrtField[] = [];
  afterAll(async () => {
    for (const f of fields) await f.release();
  });

  it('the exported file passes, and each variant below really differs from it', () => {
    expect(() => checkFieldOnnx(ONNX, model)).not.toThrow();
    for (const [title, make] of [...REFUSED, ...SAME]) expect(Buffer.from(make()).equals(Buffer.from(ONNX)), title).toBe(false);
    expect(fieldsOf(ONNX).some((f) => f.no === M.graph && f.wire === BYTES)).toBe(true);
  });

  it.each(REFUSED)('refuses %s', (_title, make, message) => {
    const e = (() => {
      try {
        checkFieldOnnx(make(), model);
      } catch (x) {
        return x;
      }
      return undefined;
    })();
    expect(e).toBeInstanceOf(OnnxGraphError);
    expect((e as OnnxGraphError).field).toBe('files.onnx');
    expect((e as OnnxGraphError).message).toMatch(message);
  });

  it.each(SAME)('accepts %s, which onnxruntime runs to the same bits', async (_title, make) => {
    const variant = make();
    checkFieldOnnx(variant, model);
    const [h, w] = [9, 11];
    const s = seededState(5, model.channels, h, w, model.noiseLevel);
    const out = async (bytes: Uint8Array): Promise<Float32Array> => {
      const f = await OrtField.create(bytes, model.channels, h, w);
      fields.push(f);
      const r = new Float32Array(s.length);
      await f.evaluate(s, r);
      return r;
    };
    expect(sameBits(await out(variant), await out(ONNX))).toBe(true);
  });
});

describe('the angle input at 0 is the graph from before it, bit for bit', () => {
  it.each([
    ['scalar spacings', false],
    ['a dx map with a scalar dy', true],
  ] as const)('f(s) through onnxruntime with %s', async (_title, map) => {
    const { ort } = await loadOrt();
    const [h, w] = [golden.height, golden.width];
    const tensor = (data: Float32Array, dims: number[]): Ort.Tensor => new ort.Tensor('float32', data, dims);
    const one = (v: number): Ort.Tensor => tensor(Float32Array.of(v), [1, 1, 1, 1]);
    const invDx = map
      ? tensor(
          Float32Array.from({ length: h * w }, (_, i) => 1 / (0.7 + (i % 5) * 0.2)),
          [1, 1, h, w],
        )
      : one(1 / 1.5);
    const feeds = { state: tensor(golden.initial, [1, model.channels, h, w]), inv_dx: invDx, inv_dy: one(1 / 0.8) };
    const run = async (bytes: Uint8Array, extra: Record<string, Ort.Tensor>): Promise<Float32Array> => {
      const session = await ort.InferenceSession.create(bytes, { executionProviders: ['wasm'], graphOptimizationLevel: 'all' });
      try {
        return (await session.run({ ...feeds, ...extra }))['ds']?.data as Float32Array;
      } finally {
        await session.release();
      }
    };
    const before = await run(PRE_ANGLE, {});
    expect(sameBits(await run(ONNX, { angle: one(0) }), before)).toBe(true);
    expect(sameBits(await run(ONNX, { angle: tensor(new Float32Array(h * w), [1, 1, h, w]) }), before)).toBe(true);
    // ...and an angle does change the field.
    expect(maxAbsDiff(await run(ONNX, { angle: one(0.5) }), before)).toBeGreaterThan(1e-2);
  });
});
