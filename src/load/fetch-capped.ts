import { FileTooLargeError, ModelFetchError, NcaError } from '../errors.js';

// Every file the runtime and the demo read (model.json, field.onnx, thumbnails, manifests)
// comes through here: the declared Content-Length is checked first, then the body is read as
// a stream and refused as soon as it passes the cap, so a huge or lying server costs at most
// the cap in memory (response.arrayBuffer() would buffer all of it before any check).

export type Fetch = (url: string) => Promise<Response>;

const errorText = (e: unknown): string => (e instanceof Error ? e.message : String(e));

/** The body of `url`, at most `cap` bytes; ModelFetchError (FileTooLargeError over the cap) names the URL. */
export async function fetchCapped(url: string, cap: number, fetchFn: Fetch = (u) => fetch(u)): Promise<Uint8Array> {
  let response: Response;
  try {
    response = await fetchFn(url);
  } catch (e) {
    throw new ModelFetchError(url, errorText(e));
  }
  if (!response.ok) {
    void response.body?.cancel().catch(() => undefined);
    throw new ModelFetchError(url, `HTTP ${response.status}`, response.status);
  }
  // A malformed header is ignored rather than trusted: the stream's cap still holds.
  const header = response.headers.get('content-length');
  const declared = header !== null && /^\d{1,15}$/.test(header.trim()) ? Number(header.trim()) : undefined;
  if (declared !== undefined && declared > cap) {
    void response.body?.cancel().catch(() => undefined);
    throw new FileTooLargeError(url, cap, declared, true);
  }
  if (response.body === null) return new Uint8Array(0);
  return readCapped(response.body, url, cap);
}

async function readCapped(body: ReadableStream<Uint8Array>, url: string, cap: number): Promise<Uint8Array> {
  const reader = body.getReader();
  const chunks: Uint8Array[] = [];
  let total = 0;
  try {
    for (;;) {
      const { done, value } = await reader.read();
      if (done) break;
      total += value.byteLength;
      if (total > cap) throw new FileTooLargeError(url, cap, total, false);
      chunks.push(value);
    }
  } catch (e) {
    await reader.cancel().catch(() => undefined);
    throw e instanceof NcaError ? e : new ModelFetchError(url, `reading the body failed (${errorText(e)})`);
  }
  const out = new Uint8Array(total);
  let offset = 0;
  for (const c of chunks) {
    out.set(c, offset);
    offset += c.byteLength;
  }
  return out;
}
