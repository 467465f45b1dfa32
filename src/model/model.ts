import { ModelFormatError, ModelRangeError, ModelShapeError, ModelTypeError, NonFiniteWeightError, UnsupportedVersionError } from '../errors.js';
import { isSolverName, SOLVER_NAMES } from '../solvers/tableaux.js';
import { decodeFloat32 } from './base64.js';
import { DEFAULT_LAPLACIAN_SPLIT_NAME, FILTERS, LAPLACIAN_SPLIT_LAP_X, MODEL_LIMITS } from './constants.generated.js';
import { checkFileRef, MAX_FILE_REF_CHARS } from './file-ref.js';
import { asArray, asInteger, asNumber, asObject, asString, type JsonObject } from './json-read.js';

// The reader's caps (anything larger is refused before it is decoded; the byte caps apply
// before a body is read, src/load/fetch-capped.ts) and the filters are Python's, the numbers
// every exporter is held to (nca_lab/model.py, model_format.py), generated into
// constants.generated.ts by `python -m nca_lab codegen`: the loader refuses no file an
// exporter writes.
export { FILTERS, MODEL_LIMITS } from './constants.generated.js';

/**
 * lap_x of each Laplacian split, 3x3 row-major (lap_y is its transpose); the Laplacian feature
 * is lap_x / dx^2 + lap_y / dy^2, so the splits differ only at dx != dy (docs/model-format.md).
 */
export const LAPLACIAN_SPLITS = LAPLACIAN_SPLIT_LAP_X satisfies Record<string, readonly number[]>;

export type LaplacianSplit = keyof typeof LAPLACIAN_SPLITS;

/** What a model.json without `laplacian_split` means. */
export const DEFAULT_LAPLACIAN_SPLIT: LaplacianSplit = DEFAULT_LAPLACIAN_SPLIT_NAME;

/** Training metadata: shown to users, never used by the runtime. */
export interface TrainingInfo {
  readonly source: string;
  readonly texture?: string;
  readonly solver?: string;
  readonly dt?: number;
  readonly iterations?: number | null;
  readonly finalLoss?: number | null;
  readonly raw: JsonObject;
}

/** A validated Noise-NCA model (docs/model-format.md, version 1). */
export interface NcaModel {
  readonly name: string;
  readonly channels: number;
  readonly hidden: number;
  readonly noiseLevel: number;
  readonly laplacianSplit: LaplacianSplit;
  /** [hidden, 4 * channels] row-major; feature 4c + f, f in (identity, sobel_x, sobel_y, laplacian). */
  readonly w1: Float32Array;
  /** [hidden] */
  readonly b1: Float32Array;
  /** [channels, hidden] row-major. */
  readonly w2: Float32Array;
  /** References relative to model.json (checked by src/model/file-ref.ts); onnxSha256 is field.onnx's SHA-256, lowercase hex. */
  readonly files: { readonly onnx?: string; readonly onnxSha256?: string; readonly thumbnail?: string };
  readonly training?: TrainingInfo;
}

/** Parses model.json text; the text length is capped before JSON.parse runs. */
export function parseModelText(text: string): NcaModel {
  if (text.length > MODEL_LIMITS.maxJsonChars) {
    throw new ModelRangeError('model.json', `${text.length} characters exceeds ${MODEL_LIMITS.maxJsonChars}`);
  }
  let json: unknown;
  try {
    json = JSON.parse(text);
  } catch (e) {
    throw new ModelFormatError('model.json', `not valid JSON (${e instanceof Error ? e.message : String(e)})`);
  }
  return parseModel(json);
}

/** Validates an already-parsed model.json value. */
export function parseModel(json: unknown): NcaModel {
  const root = asObject(json, 'model.json');
  if (root['format'] !== 'noise-nca') {
    throw new UnsupportedVersionError('format', `expected "noise-nca", got ${JSON.stringify(root['format'] ?? null)}`);
  }
  const version = root['version'];
  if (version !== 1) {
    throw new UnsupportedVersionError('version', `this reader knows version 1, got ${JSON.stringify(version ?? null)}`);
  }
  const name = asString(root['name'], 'name', MODEL_LIMITS.maxNameChars);
  const channels = asInteger(root['channels'], 'channels', MODEL_LIMITS.minChannels, MODEL_LIMITS.maxChannels);
  const hidden = asInteger(root['hidden'], 'hidden', MODEL_LIMITS.minHidden, MODEL_LIMITS.maxHidden);
  checkFilters(root['filters']);
  const laplacianSplit = readSplit(root['laplacian_split']);
  const noiseLevel = asNumber(root['noise_level'], 'noise_level');
  if (!(noiseLevel > MODEL_LIMITS.minNoiseLevel && noiseLevel <= MODEL_LIMITS.maxNoiseLevel)) {
    throw new ModelRangeError('noise_level', `${noiseLevel} is outside (${MODEL_LIMITS.minNoiseLevel}, ${MODEL_LIMITS.maxNoiseLevel}]`);
  }

  const weights = asObject(root['weights'], 'weights');
  if (weights['encoding'] !== 'base64-float32-le') {
    throw new UnsupportedVersionError('weights.encoding', `expected "base64-float32-le", got ${JSON.stringify(weights['encoding'] ?? null)}`);
  }
  const w1 = readTensor(weights['w1'], 'weights.w1', [hidden, 4 * channels]);
  const b1 = readTensor(weights['b1'], 'weights.b1', [hidden]);
  const w2 = readTensor(weights['w2'], 'weights.w2', [channels, hidden]);
  const training = root['training'] === undefined ? undefined : readTraining(root['training']);
  return {
    name,
    channels,
    hidden,
    noiseLevel,
    laplacianSplit,
    w1,
    b1,
    w2,
    files: readFiles(root['files']),
    ...(training ? { training } : {}),
  };
}

function checkFilters(v: unknown): void {
  const filters = asArray(v, 'filters', 16);
  if (filters.length !== FILTERS.length || filters.some((f, i) => f !== FILTERS[i])) {
    throw new ModelFormatError('filters', `expected exactly ${JSON.stringify(FILTERS)} in version 1`);
  }
}

function readSplit(v: unknown): LaplacianSplit {
  if (v === undefined) return DEFAULT_LAPLACIAN_SPLIT;
  const split = asString(v, 'laplacian_split', 64);
  if (!Object.hasOwn(LAPLACIAN_SPLITS, split)) {
    throw new ModelFormatError('laplacian_split', `expected one of ${JSON.stringify(Object.keys(LAPLACIAN_SPLITS))}, got ${JSON.stringify(split)}`);
  }
  return split as LaplacianSplit;
}

function readTensor(v: unknown, field: string, shape: readonly number[]): Float32Array {
  const t = asObject(v, field);
  const declared = asArray(t['shape'], `${field}.shape`, 8).map((d, i) => asInteger(d, `${field}.shape[${i}]`, 0, 1 << 20));
  if (declared.length !== shape.length || declared.some((d, i) => d !== shape[i])) {
    throw new ModelShapeError(`${field}.shape`, `expected ${JSON.stringify(shape)}, got ${JSON.stringify(declared)}`);
  }
  const count = shape.reduce((a, b) => a * b, 1);
  // Refuse oversized strings before decoding them: the exact length is known.
  const data = asString(t['data'], `${field}.data`, 4 * Math.ceil((count * 4) / 3));
  const values = decodeFloat32(data, count, `${field}.data`);
  const bad = values.findIndex((x) => !Number.isFinite(x));
  if (bad >= 0) throw new NonFiniteWeightError(`${field}.data`, bad);
  return values;
}

function readFiles(v: unknown): NcaModel['files'] {
  if (v === undefined) return {};
  const files = asObject(v, 'files');
  const out: { onnx?: string; onnxSha256?: string; thumbnail?: string } = {};
  for (const key of ['onnx', 'thumbnail'] as const) {
    const p = files[key];
    if (p === undefined || p === null) continue;
    // Relative to model.json and inside its folder: the grammar is checked here, the resolved URL at load.
    out[key] = checkFileRef(asString(p, `files.${key}`, MAX_FILE_REF_CHARS), `files.${key}`);
  }
  const digest = files['onnx_sha256'];
  if (digest !== undefined && digest !== null) {
    const hex = asString(digest, 'files.onnx_sha256', 64);
    if (!/^[0-9a-f]{64}$/.test(hex)) throw new ModelFormatError('files.onnx_sha256', `must be 64 lowercase hex digits, got ${JSON.stringify(hex)}`);
    if (out.onnx === undefined) throw new ModelFormatError('files.onnx_sha256', 'is given without files.onnx');
    out.onnxSha256 = hex;
  }
  // model.json is the one source of truth of the weights: a field.onnx is run only when bound to it.
  if (out.onnx !== undefined && out.onnxSha256 === undefined) {
    throw new ModelFormatError('files.onnx_sha256', 'is missing: files.onnx needs its SHA-256 (re-export, or run scripts/migrate-models.sh)');
  }
  return out;
}

function readTraining(v: unknown): TrainingInfo {
  const t = asObject(v, 'training');
  const source = asString(t['source'], 'training.source');
  const optString = (k: string): string | undefined => (t[k] === undefined || t[k] === null ? undefined : asString(t[k], `training.${k}`));
  const optNumber = (k: string): number | null | undefined => {
    const x = t[k];
    if (x === undefined) return undefined;
    if (x === null) return null;
    return asNumber(x, `training.${k}`);
  };
  const texture = optString('texture');
  const solver = optString('solver');
  // Hosts run a model with its training solver: an unknown name is an error here, never a silent Euler.
  if (solver !== undefined && !isSolverName(solver)) {
    throw new ModelFormatError('training.solver', `expected one of ${JSON.stringify(SOLVER_NAMES)}, got ${JSON.stringify(solver)}`);
  }
  const dt = optNumber('dt');
  const iterations = optNumber('iterations');
  const finalLoss = optNumber('final_loss');
  if (t['dt'] === null) throw new ModelTypeError('training.dt', 'expected a number, got null');
  return {
    source,
    raw: t,
    ...(texture !== undefined ? { texture } : {}),
    ...(solver !== undefined ? { solver } : {}),
    ...(typeof dt === 'number' ? { dt } : {}),
    ...(iterations !== undefined ? { iterations } : {}),
    ...(finalLoss !== undefined ? { finalLoss } : {}),
  };
}
