import { CpuEngine } from './cpu/cpu-engine.js';
import type { EngineOptions, NcaEngine } from './engine.js';
import { NoAdapterError, OnnxMissingError, WebGPUUnavailableError } from './errors.js';
import { GpuEngine, type GpuEngineOptions } from './gpu/gpu-engine.js';
import type { LoadedModel } from './load.js';

export interface CreateEngineOptions extends GpuEngineOptions {
  /** 'auto' (default): WebGPU when an adapter is available, else the CPU engine. */
  readonly backend?: 'auto' | 'webgpu' | 'cpu';
}

/** An engine of either kind (NcaEngine includes render; kept as a name for existing imports). */
export type AnyEngine = NcaEngine;

/**
 * Creates an engine for a loaded model. In 'auto' mode a missing WebGPU or adapter
 * falls back to the CPU engine (which needs the model's field.onnx); any other
 * failure is reported, not hidden behind the fallback.
 */
export async function createEngine(loaded: LoadedModel, options: CreateEngineOptions): Promise<AnyEngine> {
  const backend = options.backend ?? 'auto';
  if (backend !== 'cpu') {
    try {
      return await GpuEngine.create(loaded.model, options);
    } catch (e) {
      const unavailable = e instanceof WebGPUUnavailableError || e instanceof NoAdapterError;
      if (backend === 'webgpu' || !unavailable) throw e;
    }
  }
  return createCpu(loaded, options);
}

function createCpu(loaded: LoadedModel, options: EngineOptions): Promise<CpuEngine> {
  if (!loaded.onnx) throw new OnnxMissingError(`model ${loaded.model.name} has no field.onnx, which the CPU engine needs`);
  return CpuEngine.create(loaded.model, loaded.onnx, options);
}
