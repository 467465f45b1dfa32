import { NcaError } from './errors.js';
import { type NcaModel, parseModelText } from './model.js';

/** A validated model plus the bytes of its field.onnx when it has one. */
export interface LoadedModel {
  readonly model: NcaModel;
  readonly onnx?: Uint8Array;
}

/** A network or HTTP failure while fetching a model's files. */
export class ModelFetchError extends NcaError {
  override name = 'ModelFetchError';
  constructor(
    readonly url: string,
    message: string,
  ) {
    super(`${url}: ${message}`);
  }
}

type Fetch = (url: string) => Promise<Response>;

/** Fetches and validates model.json, then its field.onnx (relative to model.json) if listed. */
export async function loadModel(modelUrl: string | URL, fetchFn: Fetch = (u) => fetch(u)): Promise<LoadedModel> {
  const base = new URL(modelUrl, (globalThis as { location?: { href: string } }).location?.href);
  const model = parseModelText(await (await get(base.href, fetchFn)).text());
  if (!model.files.onnx) return { model };
  const onnxUrl = new URL(model.files.onnx, base).href;
  const onnx = new Uint8Array(await (await get(onnxUrl, fetchFn)).arrayBuffer());
  return { model, onnx };
}

async function get(url: string, fetchFn: Fetch): Promise<Response> {
  let response: Response;
  try {
    response = await fetchFn(url);
  } catch (e) {
    throw new ModelFetchError(url, e instanceof Error ? e.message : String(e));
  }
  if (!response.ok) throw new ModelFetchError(url, `HTTP ${response.status}`);
  return response;
}
