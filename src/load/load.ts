import { ModelFetchError, ModelFormatError } from '../errors.js';
import { resolveFileRef } from '../model/file-ref.js';
import { MODEL_LIMITS, type NcaModel, parseModelText } from '../model/model.js';
import { checkFieldOnnx } from '../onnx/field-onnx-check.js';
import { type Fetch, type FetchOptions, fetchCapped } from './fetch-capped.js';
import { checkOnnxDigest } from './onnx-digest.js';

/** A validated model plus the bytes of its field.onnx when it has one. */
export interface LoadedModel {
  readonly model: NcaModel;
  readonly onnx?: Uint8Array;
}

export { ModelFetchError } from '../errors.js';
export type { Fetch } from './fetch-capped.js';

export interface LoadOptions extends FetchOptions {
  /** Default: the global fetch. */
  readonly fetch?: Fetch;
}

/**
 * Fetches and validates model.json, then its field.onnx (relative to model.json, same origin)
 * if listed, each under its MODEL_LIMITS byte cap. field.onnx must hash to files.onnx_sha256 and
 * be the field graph of model.json's weights (src/onnx/field-onnx-check.ts): every mismatch is a
 * typed error here, never at an engine's first step. Each file has a deadline
 * (`timeoutMs`, default 30 s: FetchTimeoutError). The second argument may be a fetch (as
 * before) or the options.
 */
export async function loadModel(modelUrl: string | URL, fetchOrOptions: Fetch | LoadOptions = {}): Promise<LoadedModel> {
  const options: LoadOptions = typeof fetchOrOptions === 'function' ? { fetch: fetchOrOptions } : fetchOrOptions;
  const fetchFn = options.fetch;
  const base = modelBase(modelUrl);
  const model = parseModelText(decodeUtf8(await fetchCapped(base.href, MODEL_LIMITS.maxJsonBytes, fetchFn, options)));
  const { onnx: ref, onnxSha256 } = model.files;
  if (ref === undefined || onnxSha256 === undefined) return { model };
  const onnx = await fetchCapped(resolveFileRef(ref, base, 'files.onnx').href, MODEL_LIMITS.maxOnnxBytes, fetchFn, options);
  checkOnnxDigest(onnx, onnxSha256);
  checkFieldOnnx(onnx, model);
  return { model, onnx };
}

/** The model's URL, relative to the page where there is one; a typed error, not a TypeError, when it is none. */
function modelBase(modelUrl: string | URL): URL {
  try {
    return new URL(modelUrl, (globalThis as { location?: { href: string } }).location?.href);
  } catch {
    throw new ModelFetchError(String(modelUrl).slice(0, 200), 'is not a valid URL');
  }
}

/** Strict UTF-8: Response.text() would replace bad bytes, hiding a corrupted file. */
function decodeUtf8(bytes: Uint8Array): string {
  try {
    return new TextDecoder('utf-8', { fatal: true }).decode(bytes);
  } catch {
    throw new ModelFormatError('model.json', 'is not valid UTF-8');
  }
}
