import { FetchTimeoutError, FileTooLargeError, ModelFetchError, NcaError } from '../errors.js';

// Every file the runtime and the demo read (model.json, field.onnx, thumbnails, manifests)
// comes through here: the declared Content-Length is checked first, then the body is read as
// a stream and refused as soon as it passes the cap, so a huge or lying server costs at most
// the cap in memory (response.arrayBuffer() would buffer all of it before any check). Each
// file also has a deadline for all of it, headers and body: a server that stalls after its
// headers, or trickles a byte a second, costs at most the deadline, and the request is aborted.

/** A fetch; it is handed the signal that aborts the request at the deadline (one that ignores it is still cut off). */
export type Fetch = (url: string, init?: { readonly signal?: AbortSignal }) => Promise<Response>;

/** How long one file may take, headers and body, unless a caller says otherwise. */
export const DEFAULT_FETCH_TIMEOUT_MS = 30_000;

export interface FetchOptions {
  /** The deadline for the whole file in ms (default DEFAULT_FETCH_TIMEOUT_MS); past it, a FetchTimeoutError. */
  readonly timeoutMs?: number;
}

const errorText = (e: unknown): string => (e instanceof Error ? e.message : String(e));

/**
 * The body of `url`, at most `cap` bytes, within the deadline; ModelFetchError (FileTooLargeError
 * over the cap, FetchTimeoutError past the deadline) names the URL.
 */
export async function fetchCapped(url: string, cap: number, fetchFn: Fetch = (u, init) => fetch(u, init), options: FetchOptions = {}): Promise<Uint8Array> {
  const timeoutMs = options.timeoutMs ?? DEFAULT_FETCH_TIMEOUT_MS;
  if (!(timeoutMs > 0)) throw new RangeError(`fetch timeout must be a positive number of ms, got ${timeoutMs}`);
  const abort = new AbortController();
  const error = new FetchTimeoutError(url, timeoutMs);
  const timer = setTimeout(() => abort.abort(error), timeoutMs);
  // Rejects at the deadline, so a fetch or a read that ignores the signal is cut off too.
  const expired = new Promise<never>((_, reject) => abort.signal.addEventListener('abort', () => reject(error), { once: true }));
  expired.catch(() => undefined);
  try {
    return await fetchWithin(url, cap, fetchFn, { signal: abort.signal, expired, error });
  } finally {
    clearTimeout(timer);
  }
}

/** A file's deadline: the signal that aborts its request, a promise that rejects then, and the error it rejects with. */
interface Deadline {
  readonly signal: AbortSignal;
  readonly expired: Promise<never>;
  readonly error: FetchTimeoutError;
}

async function fetchWithin(url: string, cap: number, fetchFn: Fetch, deadline: Deadline): Promise<Uint8Array> {
  let response: Response;
  try {
    response = await Promise.race([fetchFn(url, { signal: deadline.signal }), deadline.expired]);
  } catch (e) {
    if (deadline.signal.aborted) throw deadline.error;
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
  return readCapped(response.body, url, cap, deadline);
}

async function readCapped(body: ReadableStream<Uint8Array>, url: string, cap: number, deadline: Deadline): Promise<Uint8Array> {
  const reader = body.getReader();
  const chunks: Uint8Array[] = [];
  let total = 0;
  try {
    for (;;) {
      const { done, value } = await Promise.race([reader.read(), deadline.expired]);
      if (done) break;
      total += value.byteLength;
      if (total > cap) throw new FileTooLargeError(url, cap, total, false);
      chunks.push(value);
    }
  } catch (e) {
    await reader.cancel().catch(() => undefined);
    if (deadline.signal.aborted) throw deadline.error;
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
