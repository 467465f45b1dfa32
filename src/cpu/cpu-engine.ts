import { startBlend } from '../engine/blend.js';
import { DEFAULT_DIVERGENCE_BOUND, type EngineOptions } from '../engine/engine.js';
import { EngineCore } from '../engine/engine-core.js';
import { checkGrid } from '../engine/params.js';
import type { NcaModel } from '../model/model.js';
import { BlendedOrtField } from './blended-field.js';
import { CpuBackend } from './cpu-backend.js';
import { type CpuThreads, OrtField } from './ort-field.js';

/** The deterministic CPU engine: field by onnxruntime-web wasm, stages in TypeScript (cpu-backend.ts). */
export class CpuEngine extends EngineCore {
  readonly backend = 'cpu' as const;
  /**
   * The wasm threads the field runs on and why: several where the page is cross-origin
   * isolated, else one (with the reason; options.cpuThreads asks for a count).
   */
  readonly threads: CpuThreads;

  private constructor(model: NcaModel, impl: CpuBackend, options: EngineOptions, threads: CpuThreads) {
    super(model, options);
    this.threads = threads;
    this.attach(impl, options);
  }

  /** Creates the engine on the exported field.onnx bytes. */
  static async create(model: NcaModel, onnx: Uint8Array, options: EngineOptions): Promise<CpuEngine> {
    checkGrid(options.width, options.height);
    const own = await OrtField.create(onnx, model.channels, options.height, options.width, options.cpuThreads);
    const field = new BlendedOrtField(own, options.width * options.height);
    let engine: CpuEngine;
    try {
      const grid = { channels: model.channels, width: options.width, height: options.height, noiseLevel: model.noiseLevel };
      engine = new CpuEngine(model, new CpuBackend(field, { ...grid, divergenceBound: options.divergenceBound ?? DEFAULT_DIVERGENCE_BOUND }), options, own.threads);
    } catch (e) {
      await field.release();
      throw e;
    }
    return startBlend(engine, options);
  }
}
