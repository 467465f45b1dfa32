import { OnnxGraphError } from '../errors.js';
import { BYTES, bytesOf, FIXED32, int64s, intOf, readFields, text, varints, type WireField } from './protobuf.js';

// The parts of an ONNX ModelProto (onnx/onnx.proto) that the field-graph check reads
// (field-onnx-check.ts). Every other field is either cosmetic (names, doc strings, metadata:
// skipped) or refused, and a singular field given twice is refused (protobuf would keep the
// last copy, or merge messages), so the graph onnxruntime runs is the graph that was checked.

/** TensorProto.DataType values of a field graph. */
export const FLOAT = 1;
export const INT64 = 7;

export interface OnnxTensor {
  readonly name: string;
  readonly dataType: number;
  readonly dims: readonly number[];
  /** The elements as little-endian bytes (raw_data, or float_data / int64_data re-encoded). */
  readonly data: Uint8Array;
}

export interface OnnxValueInfo {
  readonly name: string;
  readonly elemType: number;
  /** undefined: no shape; else per dimension its dim_value, or null when free (a dim_param, or unset). */
  readonly dims: readonly (number | null)[] | undefined;
}

export interface OnnxAttribute {
  readonly name: string;
  readonly type: number;
  readonly i?: number;
  readonly ints?: readonly number[];
}

export interface OnnxNode {
  readonly opType: string;
  readonly domain: string;
  readonly inputs: readonly string[];
  readonly outputs: readonly string[];
  readonly attributes: readonly OnnxAttribute[];
}

export interface OnnxModel {
  readonly irVersion: number;
  readonly opsets: readonly { readonly domain: string; readonly version: number }[];
  readonly inputs: readonly OnnxValueInfo[];
  readonly outputs: readonly OnnxValueInfo[];
  readonly initializers: readonly OnnxTensor[];
  readonly nodes: readonly OnnxNode[];
}

/** A tensor of a field graph holds at most this many elements (the largest legal w1 has 327,680). */
const MAX_ELEMENTS = 1 << 24;

/** Per message: the field numbers read, and those skipped as cosmetic. Any other field is refused. */
interface Schema {
  readonly read: readonly number[];
  readonly skip: readonly number[];
}

const MODEL: Schema = { read: [1, 7, 8], skip: [2, 3, 4, 5, 6, 14] }; // 20 training_info, 25 functions: refused
const GRAPH: Schema = { read: [1, 5, 11, 12], skip: [2, 10, 17] }; // 13 value_info, 15 sparse_initializer: refused
const NODE: Schema = { read: [1, 2, 4, 5, 7], skip: [3, 6, 9] };
const ATTRIBUTE: Schema = { read: [1, 3, 8, 20], skip: [13] }; // tensors, graphs, strings, floats: refused
const TENSOR: Schema = { read: [1, 2, 4, 7, 8, 9, 14], skip: [12, 16] }; // 13 external_data, 3 segment: refused
const VALUE_INFO: Schema = { read: [1, 2], skip: [3, 4] };
const TYPE: Schema = { read: [1], skip: [6] }; // only tensor types
const TENSOR_TYPE: Schema = { read: [1, 2], skip: [] };
const SHAPE: Schema = { read: [1], skip: [] };
const DIMENSION: Schema = { read: [1, 2], skip: [3] };
const OPSET: Schema = { read: [1, 2], skip: [] };

function fieldsOf(buf: Uint8Array, where: string, schema: Schema): WireField[] {
  const fields = readFields(buf, where);
  const bad = fields.find((f) => !schema.read.includes(f.no) && !schema.skip.includes(f.no));
  if (bad) throw new OnnxGraphError(`${where}: field ${bad.no} is not part of a field graph`);
  return fields.filter((f) => schema.read.includes(f.no));
}

function one(fields: readonly WireField[], no: number, where: string): WireField | undefined {
  const found = fields.filter((f) => f.no === no);
  if (found.length > 1) throw new OnnxGraphError(`${where}: field ${no} appears ${found.length} times`);
  return found[0];
}

const all = (fields: readonly WireField[], no: number): WireField[] => fields.filter((f) => f.no === no);
const str = (f: WireField | undefined, where: string): string => (f ? text(f, where) : '');

/** Parses field.onnx's bytes (a ModelProto); OnnxGraphError on any malformed or unexpected field. */
export function parseOnnx(bytes: Uint8Array): OnnxModel {
  const model = fieldsOf(bytes, 'model', MODEL);
  const graphField = one(model, 7, 'model');
  if (!graphField) throw new OnnxGraphError('model: no graph');
  const graph = fieldsOf(bytesOf(graphField, 'model.graph'), 'graph', GRAPH);
  const ir = one(model, 1, 'model');
  return {
    irVersion: ir ? intOf(ir, 'model.ir_version') : 0,
    opsets: all(model, 8).map((f, i) => parseOpset(bytesOf(f, 'model.opset_import'), `model.opset_import[${i}]`)),
    inputs: all(graph, 11).map((f, i) => parseValueInfo(bytesOf(f, 'graph.input'), `graph.input[${i}]`)),
    outputs: all(graph, 12).map((f, i) => parseValueInfo(bytesOf(f, 'graph.output'), `graph.output[${i}]`)),
    initializers: all(graph, 5).map((f, i) => parseTensor(bytesOf(f, 'graph.initializer'), `graph.initializer[${i}]`)),
    nodes: all(graph, 1).map((f, i) => parseNode(bytesOf(f, 'graph.node'), `graph.node[${i}]`)),
  };
}

function parseOpset(buf: Uint8Array, where: string): OnnxModel['opsets'][number] {
  const f = fieldsOf(buf, where, OPSET);
  const version = one(f, 2, where);
  return { domain: str(one(f, 1, where), `${where}.domain`), version: version ? intOf(version, `${where}.version`) : 0 };
}

function parseValueInfo(buf: Uint8Array, where: string): OnnxValueInfo {
  const f = fieldsOf(buf, where, VALUE_INFO);
  const name = str(one(f, 1, where), `${where}.name`);
  const typeField = one(f, 2, where);
  if (!typeField) throw new OnnxGraphError(`${where} (${name}): no type`);
  const tensorField = one(fieldsOf(bytesOf(typeField, where), `${where}.type`, TYPE), 1, `${where}.type`);
  if (!tensorField) throw new OnnxGraphError(`${where} (${name}): not a tensor type`);
  const tensor = fieldsOf(bytesOf(tensorField, where), `${where}.type.tensor_type`, TENSOR_TYPE);
  const elem = one(tensor, 1, where);
  const shape = one(tensor, 2, where);
  const dims = shape ? all(fieldsOf(bytesOf(shape, where), `${where}.shape`, SHAPE), 1).map((d, i) => parseDim(bytesOf(d, where), `${where}.shape.dim[${i}]`)) : undefined;
  return { name, elemType: elem ? intOf(elem, `${where}.elem_type`) : 0, dims };
}

function parseDim(buf: Uint8Array, where: string): number | null {
  const f = fieldsOf(buf, where, DIMENSION);
  const value = one(f, 1, where);
  const param = one(f, 2, where);
  if (value && param) throw new OnnxGraphError(`${where}: both dim_value and dim_param`);
  if (param) str(param, where); // a name, checked to be text
  return value ? intOf(value, where) : null;
}

function parseNode(buf: Uint8Array, where: string): OnnxNode {
  const f = fieldsOf(buf, where, NODE);
  return {
    opType: str(one(f, 4, where), `${where}.op_type`),
    domain: str(one(f, 7, where), `${where}.domain`),
    inputs: all(f, 1).map((x) => text(x, `${where}.input`)),
    outputs: all(f, 2).map((x) => text(x, `${where}.output`)),
    attributes: all(f, 5).map((x, i) => parseAttribute(bytesOf(x, where), `${where}.attribute[${i}]`)),
  };
}

function parseAttribute(buf: Uint8Array, where: string): OnnxAttribute {
  const f = fieldsOf(buf, where, ATTRIBUTE);
  const type = one(f, 20, where);
  const i = one(f, 3, where);
  const ints = all(f, 8).flatMap((x) => varints(x, `${where}.ints`));
  return {
    name: str(one(f, 1, where), `${where}.name`),
    type: type ? intOf(type, `${where}.type`) : 0,
    ...(i ? { i: intOf(i, `${where}.i`) } : {}),
    ...(all(f, 8).length > 0 ? { ints } : {}),
  };
}

function parseTensor(buf: Uint8Array, where: string): OnnxTensor {
  const f = fieldsOf(buf, where, TENSOR);
  const name = str(one(f, 8, where), `${where}.name`);
  const at = `${where} (${name})`;
  const location = one(f, 14, where);
  if (location && intOf(location, at) !== 0) throw new OnnxGraphError(`${at}: external data is not allowed`);
  const typeField = one(f, 2, where);
  const dataType = typeField ? intOf(typeField, `${at}.data_type`) : 0;
  const dims = all(f, 1).flatMap((x) => varints(x, `${at}.dims`));
  let count = 1;
  for (const d of dims) {
    count *= d;
    if (!Number.isInteger(d) || count > MAX_ELEMENTS) throw new OnnxGraphError(`${at}: dims ${JSON.stringify(dims)} are not a tensor of at most ${MAX_ELEMENTS} elements`);
  }
  const size = dataType === FLOAT ? 4 : dataType === INT64 ? 8 : 0;
  if (size === 0) throw new OnnxGraphError(`${at}: data type ${dataType} is not float32 or int64`);
  const raw = one(f, 9, where);
  const floats = all(f, 4);
  const longs = all(f, 7);
  if ((raw ? 1 : 0) + (floats.length > 0 ? 1 : 0) + (longs.length > 0 ? 1 : 0) !== 1) {
    throw new OnnxGraphError(`${at}: exactly one of raw_data, float_data, int64_data must hold the values`);
  }
  let data: Uint8Array;
  if (raw) data = bytesOf(raw, at);
  else if (floats.length > 0) data = floatData(floats, dataType, at);
  else data = int64Data(longs, dataType, at);
  if (data.length !== count * size) throw new OnnxGraphError(`${at}: holds ${data.length} bytes, dims ${JSON.stringify(dims)} need ${count * size}`);
  return { name, dataType, dims, data };
}

function floatData(fields: readonly WireField[], dataType: number, at: string): Uint8Array {
  if (dataType !== FLOAT) throw new OnnxGraphError(`${at}: float_data in a tensor of type ${dataType}`);
  for (const x of fields) {
    if (x.wire !== FIXED32 && !(x.wire === BYTES && x.bytes.length % 4 === 0)) throw new OnnxGraphError(`${at}: malformed float_data`);
  }
  const out = new Uint8Array(fields.reduce((n, x) => n + x.bytes.length, 0));
  let offset = 0;
  for (const x of fields) {
    out.set(x.bytes, offset);
    offset += x.bytes.length;
  }
  return out;
}

function int64Data(fields: readonly WireField[], dataType: number, at: string): Uint8Array {
  if (dataType !== INT64) throw new OnnxGraphError(`${at}: int64_data in a tensor of type ${dataType}`);
  const values = fields.flatMap((x) => int64s(x, `${at}.int64_data`));
  const out = new Uint8Array(values.length * 8);
  const view = new DataView(out.buffer);
  for (const [i, v] of values.entries()) view.setBigInt64(i * 8, v, true);
  return out;
}
