import { createServer, type IncomingMessage, type ServerResponse } from 'node:http';
import type { AddressInfo } from 'node:net';

// A real HTTP server on 127.0.0.1 for the loader tests: the runtime's own fetch path
// (Content-Length, streamed bodies, cancellation) runs against it, nothing is mocked.

export type Route = (req: IncomingMessage, res: ServerResponse) => void;

export interface TestServer {
  /** e.g. http://127.0.0.1:40123 */
  readonly origin: string;
  /** Paths requested so far, in order. */
  readonly requested: string[];
  route(path: string, handler: Route): void;
  /** Serves `body` at `path` (with its Content-Length unless `chunked`). */
  serve(path: string, body: Uint8Array | string, options?: { chunked?: boolean; contentLength?: number }): void;
  close(): Promise<void>;
}

export async function startServer(): Promise<TestServer> {
  const routes = new Map<string, Route>();
  const requested: string[] = [];
  const server = createServer((req, res) => {
    const path = new URL(req.url ?? '/', 'http://x').pathname;
    requested.push(path);
    const handler = routes.get(path);
    if (handler) handler(req, res);
    else res.writeHead(404).end('not found');
  });
  await new Promise<void>((resolve) => server.listen(0, '127.0.0.1', resolve));
  const { port } = server.address() as AddressInfo;
  return {
    origin: `http://127.0.0.1:${port}`,
    requested,
    route: (path, handler) => routes.set(path, handler),
    serve(path, body, options = {}) {
      const bytes = typeof body === 'string' ? Buffer.from(body, 'utf8') : Buffer.from(body);
      routes.set(path, (_req, res) => {
        const headers: Record<string, string | number> = { 'content-type': 'application/octet-stream' };
        if (!options.chunked) headers['content-length'] = options.contentLength ?? bytes.length;
        res.writeHead(200, headers);
        res.end(bytes);
      });
    },
    close: () =>
      new Promise<void>((resolve) => {
        server.closeAllConnections();
        server.close(() => resolve());
      }),
  };
}

/** Writes `chunk` until the client goes away: a body without end, `sent()` bytes so far. */
export function endless(chunk: Uint8Array, headers: Record<string, string | number> = {}): { route: Route; sent: () => number } {
  let sent = 0;
  const route: Route = (_req, res) => {
    res.writeHead(200, { 'content-type': 'application/octet-stream', ...headers });
    const pump = (): void => {
      while (!res.destroyed && res.write(chunk)) sent += chunk.length;
      if (!res.destroyed) res.once('drain', pump);
    };
    res.on('close', () => undefined);
    pump();
  };
  return { route, sent: () => sent };
}

/**
 * A server that sends its headers (Content-Length `length`) and then `perTick` bytes every
 * `tickMs` (0 bytes: it stalls after the headers); `closed()` says whether the client went away.
 */
export function trickle(length: number, perTick: number, tickMs: number): { route: Route; closed: () => boolean } {
  let closed = false;
  const route: Route = (req, res) => {
    res.writeHead(200, { 'content-type': 'application/octet-stream', 'content-length': length });
    res.flushHeaders();
    let sent = 0;
    const timer = setInterval(() => {
      if (perTick === 0 || res.destroyed) return;
      const n = Math.min(perTick, length - sent);
      res.write(Buffer.alloc(n, 1));
      sent += n;
      if (sent >= length) {
        clearInterval(timer);
        res.end();
      }
    }, tickMs);
    req.socket.on('close', () => {
      closed = true;
      clearInterval(timer);
    });
  };
  return { route, closed: () => closed };
}
