// The legacy CPU engine, as it was before its rewrite (src/cpu/ at commit 49ba14b): onnxruntime-web's
// all-in-one build (its 29.5 MB .wasm, WebGPU backend included), one thread, a new input
// tensor per field evaluation, the result copied into a preallocated k, and the plain
// combination loop. Kept only for the "before" rows of `npm run bench`, which times it
// interleaved with today's engine; nothing else imports it.
import { DEFAULT_DIVERGENCE_BOUND, type EngineOptions } from '../../src/engine/engine.js';
import { EngineCore } from '../../src/engine/engine-core.js';
import { checkGrid } from '../../src/engine/params.js';
import type { NcaModel } from '../../src/model/model.js';
import { LegacyCpuBackend } from './cpu-backend.js';
import { LegacyOrtField } from './ort-field.js';

/** The deterministic CPU engine: field by onnxruntime-web wasm, stages in TypeScript (cpu-backend.ts). */
export class LegacyCpuEngine extends EngineCore {
  readonly backend = 'cpu' as const;

  private constructor(model: NcaModel, impl: LegacyCpuBackend, options: EngineOptions) {
    super(model, options);
    this.attach(impl, options);
  }

  /** Creates the engine on the exported field.onnx bytes. */
  static async create(model: NcaModel, onnx: Uint8Array, options: EngineOptions): Promise<LegacyCpuEngine> {
    checkGrid(options.width, options.height);
    const field = await LegacyOrtField.create(onnx, model.channels, options.height, options.width);
    try {
      const grid = { channels: model.channels, width: options.width, height: options.height, noiseLevel: model.noiseLevel };
      return new LegacyCpuEngine(model, new LegacyCpuBackend(field, { ...grid, divergenceBound: options.divergenceBound ?? DEFAULT_DIVERGENCE_BOUND }), options);
    } catch (e) {
      await field.release();
      throw e;
    }
  }
}
