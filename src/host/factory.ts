import { CpuEngine } from '../cpu/cpu-engine.js';
import type { EngineOptions, NcaEngine } from '../engine/engine.js';
import { OnnxMissingError } from '../errors.js';
import { defaultGpu } from '../gpu/device.js';
import { GpuEngine, type GpuEngineOptions } from '../gpu/gpu-engine.js';
import type { LoadedModel } from '../load/load.js';
import { type BackendPreference, chooseBackend, leaseSharedDevice } from './backend.js';

export interface CreateEngineOptions extends GpuEngineOptions {
  /**
   * 'auto' (default): WebGPU on a hardware adapter, else the CPU engine (no WebGPU, no
   * adapter, or a software fallback adapter; src/host/backend.ts). 'webgpu' and 'cpu' force one.
   */
  readonly backend?: BackendPreference;
}

/** An engine of either kind (NcaEngine includes render; kept as a name for existing imports). */
export type AnyEngine = NcaEngine;

/**
 * Creates an engine for a loaded model. A WebGPU engine runs on `options.device` when given
 * (the caller's, never destroyed by the engine), else on the shared device of `options.gpu`
 * (default navigator.gpu), which the engine gives back on destroy(). The CPU engine needs
 * the model's field.onnx. Only a missing WebGPU or adapter (or a fallback adapter, under
 * 'auto') leads to the CPU engine; any other failure is reported, not hidden behind it.
 */
export async function createEngine(loaded: LoadedModel, options: CreateEngineOptions): Promise<AnyEngine> {
  const pref = options.backend ?? 'auto';
  if (pref === 'cpu') return createCpu(loaded, options);
  if (options.device) return GpuEngine.create(loaded.model, options);
  const gpu = options.gpu ?? defaultGpu();
  if (pref === 'auto' && (await chooseBackend('auto', gpu)).backend === 'cpu') return createCpu(loaded, options);
  const lease = await leaseSharedDevice(gpu);
  return GpuEngine.create(loaded.model, { ...options, lease });
}

function createCpu(loaded: LoadedModel, options: EngineOptions): Promise<CpuEngine> {
  if (!loaded.onnx) throw new OnnxMissingError(`model ${loaded.model.name} has no field.onnx, which the CPU engine needs`);
  return CpuEngine.create(loaded.model, loaded.onnx, options);
}
