// The legacy CPU engine, as it was before its rewrite (src/cpu/ at commit 49ba14b): onnxruntime-web's
// all-in-one build (its 29.5 MB .wasm, WebGPU backend included), one thread, a new input
// tensor per field evaluation, the result copied into a preallocated k, and the plain
// combination loop. Kept only for the "before" rows of `npm run bench`, which times it
// interleaved with today's engine; nothing else imports it.
import type * as Ort from 'onnxruntime-web';
import { ModelFormatError } from '../../src/errors.js';

// The update field f(s) through onnxruntime-web's wasm backend on the exported
// field.onnx (docs/model-format.md). One thread, so results are deterministic.

type OrtModule = typeof Ort;

let ortModule: Promise<OrtModule> | undefined;

// onnxruntime-web's wasm backend runs one inference at a time per page ("Session already
// started" otherwise), so runs of every session (two engines side by side, several
// widgets) are queued here.
let runQueue: Promise<unknown> = Promise.resolve();
function serialized<T>(fn: () => Promise<T>): Promise<T> {
  const run = runQueue.then(fn, fn);
  runQueue = run.catch(() => undefined);
  return run;
}

/** Loads onnxruntime-web once; it finds its .wasm next to its own module, offline. */
export function loadOrt(): Promise<OrtModule> {
  ortModule ??= import('onnxruntime-web').then((ort) => {
    // Threads would make reductions order-dependent and need cross-origin isolation.
    ort.env.wasm.numThreads = 1;
    return ort;
  });
  return ortModule;
}

export class LegacyOrtField {
  private invDx: Ort.Tensor;
  private invDy: Ort.Tensor;
  private angle: Ort.Tensor;

  private constructor(
    private readonly ort: OrtModule,
    private readonly session: Ort.InferenceSession,
    private readonly shape: readonly [number, number, number, number],
  ) {
    this.invDx = new ort.Tensor('float32', new Float32Array([1]), [1, 1, 1, 1]);
    this.invDy = this.invDx;
    this.angle = new ort.Tensor('float32', new Float32Array([0]), [1, 1, 1, 1]);
  }

  static async create(onnx: Uint8Array, channels: number, height: number, width: number): Promise<LegacyOrtField> {
    const ort = await loadOrt();
    const session = await ort.InferenceSession.create(onnx, { executionProviders: ['wasm'], graphOptimizationLevel: 'all' });
    return new LegacyOrtField(ort, session, [1, channels, height, width]);
  }

  /** Inverse spacings: length 1 (a scalar) or H x W (a per-pixel map). */
  setInverseSpacing(invDx: Float32Array, invDy: Float32Array): void {
    const [, , h, w] = this.shape;
    const dims = (a: Float32Array): number[] => (a.length === 1 ? [1, 1, 1, 1] : [1, 1, h, w]);
    this.invDx = new this.ort.Tensor('float32', invDx, dims(invDx));
    this.invDy = new this.ort.Tensor('float32', invDy, dims(invDy));
  }

  /** The perception angle input that field.onnx gained after the CPU engine's rewrite: length 1 or H x W, as src/cpu/ort-field.ts feeds it. */
  setAngle(angle: Float32Array): void {
    const [, , h, w] = this.shape;
    this.angle = new this.ort.Tensor('float32', angle, angle.length === 1 ? [1, 1, 1, 1] : [1, 1, h, w]);
  }

  /** out = f(input); both C x H x W. */
  async evaluate(input: Float32Array, out: Float32Array): Promise<void> {
    const state = new this.ort.Tensor('float32', input, [...this.shape]);
    const result = await serialized(() => this.session.run({ state, inv_dx: this.invDx, inv_dy: this.invDy, angle: this.angle }));
    const ds = result['ds'];
    if (ds === undefined) throw new ModelFormatError('files.onnx', 'field.onnx has no output named "ds"');
    out.set(ds.data as Float32Array);
    ds.dispose();
  }

  async release(): Promise<void> {
    await this.session.release();
  }
}
