import { gzipSync } from 'node:zlib';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { FetchTimeoutError, FileTooLargeError, ModelFetchError } from '../../src/errors.js';
import { fetchCapped } from '../../src/load/fetch-capped.js';
import { loadModel } from '../../src/load/load.js';
import { endless, startServer, type TestServer, trickle } from './helpers/http-server.js';

// bodies are read as a stream under a cap, after the declared length is
// checked, against a real HTTP server (node:http) through the platform's fetch.

const CAP = 64 * 1024;
const CHUNK = new Uint8Array(16 * 1024).fill(7);

describe('fetchCapped', () => {
  let server: TestServer;
  beforeAll(async () => {
    server = await startServer();
  });
  afterAll(() => server.close());

  it('reads a body of exactly the cap, with or without Content-Length', async () => {
    const body = new Uint8Array(CAP).map((_, i) => i % 251);
    server.serve('/exact', body);
    server.serve('/exact-chunked', body, { chunked: true });
    for (const path of ['/exact', '/exact-chunked']) expect(await fetchCapped(`${server.origin}${path}`, CAP)).toEqual(body);
    server.serve('/empty', new Uint8Array(0));
    expect((await fetchCapped(`${server.origin}/empty`, CAP)).length).toBe(0);
  });

  it('refuses a declared Content-Length over the cap before reading the body, naming the URL and the cap', async () => {
    // 600 MB declared (the size of the report), of which the server sends a little.
    const huge = endless(CHUNK, { 'content-length': 600 * 1024 * 1024 });
    server.route('/declared', huge.route);
    const url = `${server.origin}/declared`;
    const e = await fetchCapped(url, CAP).catch((x: unknown) => x);
    expect(e).toBeInstanceOf(FileTooLargeError);
    expect(e).toBeInstanceOf(ModelFetchError);
    const t = e as FileTooLargeError;
    expect([t.url, t.cap, t.size]).toEqual([url, CAP, 600 * 1024 * 1024]);
    expect(t.message).toContain(url);
    expect(t.message).toContain(`${CAP} bytes`);
  });

  it('stops an endless body without Content-Length as soon as it passes the cap', async () => {
    const stream = endless(CHUNK);
    server.route('/endless', stream.route);
    const t0 = performance.now();
    const e = await fetchCapped(`${server.origin}/endless`, CAP).catch((x: unknown) => x);
    expect(e).toBeInstanceOf(FileTooLargeError);
    const t = e as FileTooLargeError;
    // The error says how much was read: more than the cap, by at most one network chunk.
    expect(t.size).toBeGreaterThan(CAP);
    expect(t.size).toBeLessThanOrEqual(CAP + 1024 * 1024);
    expect(performance.now() - t0).toBeLessThan(5000);
  });

  it('does not trust Content-Length for a compressed body: a gzip bomb stops at the cap', async () => {
    // 64 MB of zeros is 64 KB of gzip: the header says 64 KB, the decoded body is a thousand times more.
    const bomb = gzipSync(new Uint8Array(64 * 1024 * 1024));
    server.route('/bomb', (_req, res) => {
      res.writeHead(200, { 'content-encoding': 'gzip', 'content-length': bomb.length });
      res.end(bomb);
    });
    expect(bomb.length).toBeLessThan(CAP * 2);
    const e = await fetchCapped(`${server.origin}/bomb`, CAP * 2).catch((x: unknown) => x);
    expect(e).toBeInstanceOf(FileTooLargeError);
    expect((e as FileTooLargeError).size).toBeLessThanOrEqual(CAP * 2 + 1024 * 1024);
  });

  it('an HTTP error is a ModelFetchError with its status; a refused connection one without', async () => {
    const e = (await fetchCapped(`${server.origin}/missing`, CAP).catch((x: unknown) => x)) as ModelFetchError;
    expect(e).toBeInstanceOf(ModelFetchError);
    expect(e.status).toBe(404);
    expect(e.message).toBe(`${server.origin}/missing: HTTP 404`);
    const down = await startServer();
    const origin = down.origin;
    await down.close();
    const n = (await fetchCapped(`${origin}/x`, CAP).catch((x: unknown) => x)) as ModelFetchError;
    expect(n).toBeInstanceOf(ModelFetchError);
    expect(n.status).toBeUndefined();
  });

  it('a connection cut mid-body is a ModelFetchError', async () => {
    server.route('/cut', (_req, res) => {
      res.writeHead(200, { 'content-length': 4 * CHUNK.length });
      res.write(CHUNK, () => res.destroy());
    });
    const e = await fetchCapped(`${server.origin}/cut`, CAP).catch((x: unknown) => x);
    expect(e).toBeInstanceOf(ModelFetchError);
    expect(e).not.toBeInstanceOf(FileTooLargeError);
  });

  it('a server that stalls after its headers is cut off at the deadline, with a FetchTimeoutError naming the URL, and the request is aborted', async () => {
    const stall = trickle(1000, 0, 50);
    server.route('/stall', stall.route);
    const url = `${server.origin}/stall`;
    const t0 = performance.now();
    const err = await fetchCapped(url, CAP, undefined, { timeoutMs: 400 }).catch((e: unknown) => e);
    const took = performance.now() - t0;
    expect(err).toBeInstanceOf(FetchTimeoutError);
    expect(err).toBeInstanceOf(ModelFetchError);
    expect(err).toMatchObject({ url, timeoutMs: 400 });
    expect((err as Error).message).toBe(`${url}: not received within 0.4 s (the request was aborted)`);
    expect(took).toBeGreaterThanOrEqual(390);
    await expect.poll(() => stall.closed(), { timeout: 5000 }).toBe(true);
  });

  it('a body that trickles a byte at a time is cut off at the deadline too, not only an idle connection', async () => {
    const slow = trickle(1000, 1, 20);
    server.route('/trickle', slow.route);
    await expect(fetchCapped(`${server.origin}/trickle`, CAP, undefined, { timeoutMs: 400 })).rejects.toBeInstanceOf(FetchTimeoutError);
    await expect.poll(() => slow.closed(), { timeout: 5000 }).toBe(true);
    // The same server, fast enough for its deadline, is read whole.
    server.route('/quick', trickle(50, 25, 10).route);
    expect((await fetchCapped(`${server.origin}/quick`, CAP, undefined, { timeoutMs: 5000 })).length).toBe(50);
  });

  it('a fetch that ignores the abort signal is cut off all the same; a bad deadline is a RangeError', async () => {
    const never = (): Promise<Response> => new Promise(() => undefined);
    await expect(fetchCapped('https://example.invalid/x', CAP, never, { timeoutMs: 100 })).rejects.toBeInstanceOf(FetchTimeoutError);
    for (const bad of [0, -1, Number.NaN]) await expect(fetchCapped('https://example.invalid/x', CAP, never, { timeoutMs: bad })).rejects.toBeInstanceOf(RangeError);
  });

  it('loadModel takes the deadline for model.json and field.onnx', async () => {
    server.route('/slow/model.json', trickle(1000, 0, 50).route);
    await expect(loadModel(`${server.origin}/slow/model.json`, { timeoutMs: 300 })).rejects.toBeInstanceOf(FetchTimeoutError);
  });
});
