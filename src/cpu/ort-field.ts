import type * as Ort from 'onnxruntime-web/wasm';
import { EngineConfigError, EngineStartError, ModelFormatError } from '../errors.js';

// The update field f(s) through onnxruntime-web's wasm backend on the exported field.onnx
// (docs/model-format.md). The wasm-only build (`onnxruntime-web/wasm`, a 14.8 MB .wasm)
// and nothing else: the all-in-one build's WebGPU backend (a 29.5 MB .wasm) is never used
// here. Threads where the page is cross-origin isolated, else one (planThreads); either
// way the results are the same bits (tests/e2e/cpu-threads.spec.ts checks it): the graph
// has no reduction, and its convolutions split their outputs among the threads, not sums.

type OrtModule = typeof Ort;

/** How many wasm threads onnxruntime-web computes the field with, and why. */
export interface CpuThreads {
  /** 1: the calling thread only; n > 1: it and n - 1 worker threads. */
  readonly count: number;
  readonly reason: string;
}

/** The most threads the CPU engine uses by default (onnxruntime-web's own cap). */
export const MAX_DEFAULT_THREADS = 4;

/** What planThreads looks at (globalThis in a page or in Node). */
export interface ThreadEnvironment {
  readonly node: boolean;
  readonly crossOriginIsolated: boolean;
  readonly sharedArrayBuffer: boolean;
  readonly cores: number;
}

export function threadEnvironment(): ThreadEnvironment {
  const g = globalThis as { crossOriginIsolated?: boolean; process?: { versions?: { node?: string } }; navigator?: { hardwareConcurrency?: number } };
  return {
    node: typeof g.process?.versions?.node === 'string',
    crossOriginIsolated: g.crossOriginIsolated === true,
    sharedArrayBuffer: typeof SharedArrayBuffer !== 'undefined',
    cores: g.navigator?.hardwareConcurrency ?? 1,
  };
}

export const NOT_ISOLATED_REASON =
  'one thread: the page is not cross-origin isolated (serve it with Cross-Origin-Opener-Policy: same-origin and Cross-Origin-Embedder-Policy: require-corp or credentialless for threads)';

/**
 * The thread count for a request (undefined: as many as useful, up to MAX_DEFAULT_THREADS
 * and the cores): threads need a cross-origin isolated page (SharedArrayBuffer); in Node
 * the wasm build's worker threads do not start, so Node gets one.
 */
export function planThreads(requested: number | undefined, env: ThreadEnvironment = threadEnvironment()): CpuThreads {
  if (requested !== undefined && !(Number.isInteger(requested) && requested >= 1 && requested <= 64)) {
    throw new EngineConfigError('cpuThreads', `must be an integer in [1, 64], got ${requested}`);
  }
  if (requested === 1) return { count: 1, reason: 'one thread, as asked (cpuThreads: 1)' };
  if (env.node) return { count: 1, reason: 'one thread: Node (threads are for cross-origin isolated pages)' };
  if (!env.crossOriginIsolated || !env.sharedArrayBuffer) return { count: 1, reason: NOT_ISOLATED_REASON };
  if (requested !== undefined) return { count: requested, reason: `${requested} threads, as asked (the page is cross-origin isolated)` };
  const count = Math.max(1, Math.min(MAX_DEFAULT_THREADS, Math.floor(env.cores)));
  return count === 1
    ? { count, reason: 'one thread: the page is cross-origin isolated, but the machine reports one core' }
    : { count, reason: `${count} threads: the page is cross-origin isolated (${env.cores} cores)` };
}

interface LoadedOrt {
  readonly ort: OrtModule;
  readonly threads: CpuThreads;
}

let loaded: Promise<LoadedOrt> | undefined;

/** The file onnxruntime-web's wasm build (`onnxruntime-web/wasm`) runs. */
export const ORT_WASM_FILE = 'ort-wasm-simd-threaded.wasm';

/** Where the page asked onnxruntime-web to fetch its .wasm (undefined: beside its own module). */
let wasmUrl: string | undefined;

/**
 * Fetches onnxruntime-web's .wasm from `location` instead of beside onnxruntime-web's own
 * module (where a bundler copies it from the installed package): for a page that hosts the
 * 14.8 MB file elsewhere, a CDN or a static folder. `location` is a folder (ending in `/`,
 * holding ORT_WASM_FILE) or the .wasm file's URL, relative to the page. Only the .wasm moves:
 * the JavaScript glue stays the one bundled with onnxruntime-web, so the two cannot be of
 * different versions unless the hosted file is. onnxruntime-web starts once per page, so this
 * must come before the first CPU engine starts.
 */
export function setCpuWasmLocation(location: string | URL): void {
  const base = (globalThis as { location?: { href?: string } }).location?.href;
  let url: URL;
  try {
    url = new URL(String(location), base);
  } catch {
    throw new EngineConfigError('cpuWasmLocation', `is not a URL: ${String(location)}`);
  }
  if (!url.pathname.endsWith('.wasm')) {
    if (!url.pathname.endsWith('/')) throw new EngineConfigError('cpuWasmLocation', `must be a folder ending in '/' or a .wasm file, got ${url.href}`);
    url = new URL(ORT_WASM_FILE, url);
  }
  if (loaded !== undefined && url.href !== wasmUrl) {
    throw new EngineConfigError(
      'cpuWasmLocation',
      `onnxruntime-web has already started with ${wasmUrl ?? 'the .wasm beside its module'}; set the location before the first CPU engine starts`,
    );
  }
  wasmUrl = url.href;
}

// onnxruntime-web's wasm backend runs one inference at a time per page ("Session already
// started" otherwise), so runs of every session (two engines side by side, several
// widgets) are queued here.
let runQueue: Promise<unknown> = Promise.resolve();
function serialized<T>(fn: () => Promise<T>): Promise<T> {
  const run = runQueue.then(fn, fn);
  runQueue = run.catch(() => undefined);
  return run;
}

/**
 * Loads onnxruntime-web's wasm build once per page; it finds its .wasm next to its own
 * module, offline. Its thread count is fixed when it starts, so the first CPU engine's
 * request holds for every later engine of the page (their `threads.reason` says so).
 */
export async function loadOrt(requested?: number): Promise<LoadedOrt> {
  const plan = planThreads(requested);
  loaded ??= import('onnxruntime-web/wasm').then(
    (ort) => {
      ort.env.wasm.numThreads = plan.count;
      // The object form moves the .wasm alone; a prefix string would fetch the glue from there too.
      if (wasmUrl !== undefined) ort.env.wasm.wasmPaths = { wasm: wasmUrl };
      return { ort, threads: plan };
    },
    (e: unknown) => {
      // A chunk that failed to arrive (offline) is asked for again by the next engine.
      loaded = undefined;
      throw new EngineStartError('cpu', `the CPU engine could not start: onnxruntime-web could not be loaded (${e instanceof Error ? e.message : String(e)})`, { cause: e });
    },
  );
  const got = await loaded;
  if (got.threads.count === plan.count) return got;
  return { ort: got.ort, threads: { count: got.threads.count, reason: `${got.threads.reason}; asked for ${plan.count}, but onnxruntime-web starts once per page` } };
}

let openSessions = 0;

/** onnxruntime-web sessions created and not yet released on this page (a leak check counts them). */
export function liveOrtSessions(): number {
  return openSessions;
}

/** What onnxruntime-web's start-up error means for the page, in one line. */
function startFailure(e: unknown): string {
  const text = e instanceof Error ? e.message : String(e);
  if (/wasm-unsafe-eval|Content Security Policy|Refused to compile/i.test(text)) {
    return `the page refused to compile WebAssembly (a Content-Security-Policy needs 'wasm-unsafe-eval' in script-src for the CPU engine): ${text}`;
  }
  const where = wasmUrl === undefined ? '' : ` with its .wasm from ${wasmUrl} (setCpuWasmLocation)`;
  // The bytes of "<!do": a server answered the .wasm's URL with an HTML page (a 404 page, an
  // SPA fallback, or a dev server's pre-bundled copy of onnxruntime-web looking beside itself).
  if (/expected magic word 00 61 73 6d, found 3c/.test(text)) {
    const file = wasmUrl === undefined ? 'beside its module' : `${wasmUrl}, set by setCpuWasmLocation`;
    return `onnxruntime-web's .wasm (${file}) was answered with an HTML page, not WebAssembly: serve ${ORT_WASM_FILE} beside onnxruntime-web's module (with vite's dev server, exclude onnxruntime-web from optimizeDeps) or point setCpuWasmLocation at it (${text})`;
  }
  return `onnxruntime-web failed${where} (${text})`;
}

export class OrtField {
  private invDx: Ort.Tensor;
  private invDy: Ort.Tensor;
  private angle: Ort.Tensor;
  /** One input tensor per buffer, made on its first evaluation and reused (it wraps the buffer, no copy). */
  private readonly inputs = new WeakMap<Float32Array, Ort.Tensor>();

  private constructor(
    private readonly ort: OrtModule,
    private readonly session: Ort.InferenceSession,
    private readonly shape: readonly [number, number, number, number],
    /** The wasm threads this field runs on (one count per page). */
    readonly threads: CpuThreads,
  ) {
    this.invDx = new ort.Tensor('float32', new Float32Array([1]), [1, 1, 1, 1]);
    this.invDy = this.invDx;
    this.angle = new ort.Tensor('float32', new Float32Array([0]), [1, 1, 1, 1]);
  }

  /** A field over C x H x W states; `threads` asks for a wasm thread count (see planThreads). */
  static async create(onnx: Uint8Array, channels: number, height: number, width: number, threads?: number): Promise<OrtField> {
    const { ort, threads: got } = await loadOrt(threads);
    let session: Ort.InferenceSession;
    try {
      session = await ort.InferenceSession.create(onnx, { executionProviders: ['wasm'], graphOptimizationLevel: 'all' });
    } catch (e) {
      // loadModel has checked the graph, so what fails here is the platform: say which part.
      throw new EngineStartError('cpu', `the CPU engine could not start: ${startFailure(e)}`, { cause: e });
    }
    openSessions++;
    return new OrtField(ort, session, [1, channels, height, width], got);
  }

  /** Inverse spacings: length 1 (a scalar) or H x W (a per-pixel map). */
  setInverseSpacing(invDx: Float32Array, invDy: Float32Array): void {
    const [, , h, w] = this.shape;
    const dims = (a: Float32Array): number[] => (a.length === 1 ? [1, 1, 1, 1] : [1, 1, h, w]);
    this.invDx = new this.ort.Tensor('float32', invDx, dims(invDx));
    this.invDy = new this.ort.Tensor('float32', invDy, dims(invDy));
  }

  /** The perception angle in radians: length 1 (a scalar) or H x W (a per-pixel map); the graph broadcasts it against the spacings. */
  setAngle(angle: Float32Array): void {
    const [, , h, w] = this.shape;
    this.angle = new this.ort.Tensor('float32', angle, angle.length === 1 ? [1, 1, 1, 1] : [1, 1, h, w]);
  }

  /** Takes `other`'s spacing and angle inputs (a blend partner perceives as the model does; tensors are not tied to a session). */
  matchInputs(other: OrtField): void {
    [this.invDx, this.invDy, this.angle] = [other.invDx, other.invDy, other.angle];
  }

  /**
   * f(input), both C x H x W. Without `out` it resolves to the array onnxruntime-web
   * returned (a fresh one per call, which the caller may keep: no copy); with `out` the
   * result is copied into it. `input` must not change until the promise settles.
   * (Preallocated output tensors would save onnxruntime's allocation, but its wasm backend
   * does not write them back in 1.31: the result stays in wasm memory.)
   */
  async evaluate(input: Float32Array, out?: Float32Array): Promise<Float32Array> {
    let state = this.inputs.get(input);
    if (state === undefined) {
      state = new this.ort.Tensor('float32', input, [...this.shape]);
      this.inputs.set(input, state);
    }
    const feeds = { state, inv_dx: this.invDx, inv_dy: this.invDy, angle: this.angle };
    const result = await serialized(() => this.session.run(feeds));
    const ds = result['ds'];
    if (ds === undefined) throw new ModelFormatError('files.onnx', 'field.onnx has no output named "ds"');
    const data = ds.data as Float32Array;
    if (out === undefined) return data;
    out.set(data);
    return out;
  }

  private released = false;

  /** Frees the session; idempotent. */
  async release(): Promise<void> {
    if (this.released) return;
    this.released = true;
    openSessions--;
    await this.session.release();
  }
}
