import { OnnxGraphError } from '../errors.js';
import type { NcaModel } from '../model/model.js';
import { type ExpectedGraph, type ExpectedIo, type ExpectedNode, type ExpectedTensor, expectedFieldGraph, IR_VERSION, OPSET } from './field-graph.js';
import { FLOAT, type OnnxNode, type OnnxTensor, type OnnxValueInfo, parseOnnx } from './onnx-graph.js';

// field.onnx against model.json, at load (src/load/load.ts): the graph must be exactly the field
// graph of model.json's model (field-graph.ts), its weights equal to model.json's bit for bit,
// so the CPU engine runs the same model as the WebGPU engine, and a foreign, stale or corrupted
// file is an OnnxGraphError before any engine exists rather than wrong pixels or a NaN
// reported as a divergence later.

const ATTR_INT = 2;
const ATTR_INTS = 7;
/** The inputs of the field graph before the perception angle (docs/method.md): such a file is stale, not foreign. */
const PRE_ANGLE_INPUTS = ['state', 'inv_dx', 'inv_dy'];
const PRE_ANGLE_MESSAGE =
  'field.onnx predates the perception angle: its inputs are state, inv_dx, inv_dy, and the field graph now also takes angle; rebuild it with scripts/migrate-models.sh';

/** Throws OnnxGraphError unless `onnx` is the field graph of `model`. */
export function checkFieldOnnx(onnx: Uint8Array, model: NcaModel): void {
  const graph = parseOnnx(onnx);
  if (graph.irVersion !== IR_VERSION) throw new OnnxGraphError(`ir_version is ${graph.irVersion}, expected ${IR_VERSION}`);
  const opsets = graph.opsets.map((o) => `${o.domain === 'ai.onnx' ? '' : o.domain}:${o.version}`);
  if (opsets.length !== 1 || opsets[0] !== `:${OPSET}`) throw new OnnxGraphError(`opset imports ${JSON.stringify(opsets)}, expected only the default domain at ${OPSET}`);
  const want = expectedFieldGraph(model);
  // Said apart from a generic mismatch: the fix is a re-export of the same weights, which the migration does.
  const inputNames = graph.inputs.map((v) => v.name);
  if (sameList(inputNames, PRE_ANGLE_INPUTS)) throw new OnnxGraphError(PRE_ANGLE_MESSAGE);
  checkIo('input', graph.inputs, want.inputs);
  checkIo('output', graph.outputs, want.outputs);
  checkInitializers(graph.initializers, want);
  checkNodes(graph.nodes, want.nodes);
}

function checkIo(kind: string, got: readonly OnnxValueInfo[], want: readonly ExpectedIo[]): void {
  const names = got.map((v) => v.name);
  if (names.length !== want.length || want.some((w, i) => names[i] !== w.name)) {
    throw new OnnxGraphError(`graph ${kind}s are ${JSON.stringify(names)}, expected ${JSON.stringify(want.map((w) => w.name))}`);
  }
  for (const [i, w] of want.entries()) {
    const v = got[i] as OnnxValueInfo;
    if (v.elemType !== FLOAT) throw new OnnxGraphError(`${kind} ${w.name} has element type ${v.elemType}, expected float32`);
    // A fixed grid size would fail at the first step on any other grid: free dims must stay free.
    const dims = v.dims?.map((d) => (d === null ? 'free' : d));
    const wantDims = w.dims.map((d) => (d === null ? 'free' : d));
    if (!dims || dims.length !== wantDims.length || wantDims.some((d, j) => dims[j] !== d)) {
      throw new OnnxGraphError(`${kind} ${w.name} has shape ${JSON.stringify(dims ?? null)}, expected ${JSON.stringify(wantDims)} (channels ${wantDims[1]})`);
    }
  }
}

function checkInitializers(got: readonly OnnxTensor[], want: ExpectedGraph): void {
  const byName = new Map<string, OnnxTensor>();
  for (const t of got) {
    if (byName.has(t.name)) throw new OnnxGraphError(`initializer ${JSON.stringify(t.name)} appears twice`);
    byName.set(t.name, t);
  }
  const extra = got.map((t) => t.name).filter((n) => !want.initializers.some((w) => w.name === n));
  if (extra.length > 0 || got.length !== want.initializers.length) {
    throw new OnnxGraphError(`initializers are ${JSON.stringify(got.map((t) => t.name))}, expected ${JSON.stringify(want.initializers.map((w) => w.name))}`);
  }
  for (const w of want.initializers) {
    const t = byName.get(w.name);
    if (!t) throw new OnnxGraphError(`initializer ${JSON.stringify(w.name)} is missing`);
    checkTensor(t, w);
  }
}

function checkTensor(t: OnnxTensor, w: ExpectedTensor): void {
  if (t.dataType !== w.dataType) throw new OnnxGraphError(`initializer ${w.name} has data type ${t.dataType}, expected ${w.dataType}`);
  if (t.dims.length !== w.dims.length || w.dims.some((d, i) => t.dims[i] !== d)) {
    throw new OnnxGraphError(`initializer ${w.name} has shape ${JSON.stringify(t.dims)}, expected ${JSON.stringify(w.dims)} (from model.json's channels and hidden)`);
  }
  // Bit for bit: the same float32 values the WebGPU engine reads from model.json.
  const size = w.dataType === FLOAT ? 4 : 8;
  for (let i = 0; i < w.data.length; i++) {
    if (t.data[i] !== w.data[i]) {
      throw new OnnxGraphError(`initializer ${w.name}: element ${Math.floor(i / size)} differs from ${w.source} in model.json`);
    }
  }
}

function checkNodes(got: readonly OnnxNode[], want: readonly ExpectedNode[]): void {
  if (got.length !== want.length) throw new OnnxGraphError(`graph has ${got.length} nodes, the field graph ${want.length}`);
  for (const [i, w] of want.entries()) {
    const n = got[i] as OnnxNode;
    const at = `node ${i} (${JSON.stringify(n.opType)})`;
    if (n.opType !== w.opType || (n.domain !== '' && n.domain !== 'ai.onnx')) {
      throw new OnnxGraphError(`${at}: expected ${w.opType} of the default domain, got ${JSON.stringify(n.opType)} of ${JSON.stringify(n.domain)}`);
    }
    if (!sameList(n.inputs, w.inputs) || !sameList(n.outputs, w.outputs)) {
      throw new OnnxGraphError(`${at}: ${JSON.stringify(n.inputs)} -> ${JSON.stringify(n.outputs)}, expected ${JSON.stringify(w.inputs)} -> ${JSON.stringify(w.outputs)}`);
    }
    checkAttributes(n, w, at);
  }
}

function checkAttributes(n: OnnxNode, w: ExpectedNode, at: string): void {
  const ints = Object.entries(w.ints ?? {});
  const lists = Object.entries(w.intLists ?? {});
  const names = n.attributes.map((a) => a.name);
  const wantNames = [...ints, ...lists].map(([k]) => k);
  if (names.length !== wantNames.length || new Set(names).size !== names.length || wantNames.some((k) => !names.includes(k))) {
    throw new OnnxGraphError(`${at}: attributes ${JSON.stringify(names)}, expected ${JSON.stringify(wantNames)}`);
  }
  for (const [k, v] of ints) {
    const a = n.attributes.find((x) => x.name === k);
    if (a?.type !== ATTR_INT || a.i !== v || a.ints !== undefined) throw new OnnxGraphError(`${at}: attribute ${k} must be the int ${v}`);
  }
  for (const [k, v] of lists) {
    const a = n.attributes.find((x) => x.name === k);
    if (a?.type !== ATTR_INTS || a.i !== undefined || !sameList(a.ints ?? [], v)) throw new OnnxGraphError(`${at}: attribute ${k} must be the ints ${JSON.stringify(v)}`);
  }
}

function sameList<T>(a: readonly T[], b: readonly T[]): boolean {
  return a.length === b.length && a.every((x, i) => x === b[i]);
}
