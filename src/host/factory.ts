import { CpuEngine } from '../cpu/cpu-engine.js';
import type { EngineOptions, NcaEngine } from '../engine/engine.js';
import { EngineStartError, NcaError, NoAdapterError, OnnxMissingError, WebGPUUnavailableError } from '../errors.js';
import { defaultGpu } from '../gpu/device.js';
import { GpuEngine, type GpuEngineOptions } from '../gpu/gpu-engine.js';
import type { LoadedModel } from '../load/load.js';
import { type BackendChoice, type BackendPreference, chooseBackend, leaseSharedDevice } from './backend.js';

export interface CreateEngineOptions extends GpuEngineOptions {
  /**
   * 'auto' (default): WebGPU on a hardware adapter, else the CPU engine (no WebGPU, no
   * adapter, or a software fallback adapter; src/host/backend.ts), and the other one when
   * the chosen one cannot start. 'webgpu' and 'cpu' force one.
   */
  readonly backend?: BackendPreference;
}

/** An engine of either kind (NcaEngine includes render; kept as a name for existing imports). */
export type AnyEngine = NcaEngine;

/** An engine and why it runs where it does. */
export interface StartedEngine {
  readonly engine: AnyEngine;
  readonly choice: BackendChoice;
}

/**
 * Creates an engine for a loaded model. A WebGPU engine runs on `options.device` when given
 * (the caller's, never destroyed by the engine), else on the shared device of `options.gpu`
 * (default navigator.gpu), which the engine gives back on destroy(). The CPU engine needs
 * the model's field.onnx. Only a missing WebGPU or adapter (or a fallback adapter, under
 * 'auto'), or an engine that cannot start (EngineStartError, under 'auto'), leads to the
 * other engine; any other failure is reported, not hidden behind it.
 */
export async function createEngine(loaded: LoadedModel, options: CreateEngineOptions): Promise<AnyEngine> {
  return (await startEngine(loaded, options)).engine;
}

/**
 * createEngine, and the choice it made: under 'auto', when the chosen engine fails to start
 * (EngineStartError: the page refuses WebAssembly, the device refuses the engine's buffers;
 * or no device after all), the other one is started and `choice.reason` says why. When both
 * fail, the first engine's error is thrown.
 */
export async function startEngine(loaded: LoadedModel, options: CreateEngineOptions): Promise<StartedEngine> {
  const pref = options.backend ?? 'auto';
  const gpu = options.gpu ?? defaultGpu();
  const choice = options.device ? { backend: 'webgpu' as const, reason: 'WebGPU engine on the device given' } : await choose(pref, gpu);
  try {
    return { engine: await createOn(choice.backend, loaded, options, gpu), choice };
  } catch (first) {
    if (pref !== 'auto' || options.device || !cannotStart(first)) throw first;
    const other = choice.backend === 'cpu' ? 'webgpu' : 'cpu';
    if (other === 'cpu' && !loaded.onnx) throw first;
    let engine: AnyEngine;
    try {
      engine = await createOn(other, loaded, options, gpu);
    } catch {
      throw first;
    }
    const label = other === 'cpu' ? 'CPU engine (onnxruntime-web wasm)' : `WebGPU engine${engine instanceof GpuEngine ? ` on ${engine.adapterName}` : ''}`;
    return { engine, choice: { backend: other, reason: `${label}: ${messageOf(first)}` } };
  }
}

/** chooseBackend, except that 'webgpu' stays WebGPU: without a device its lease throws the typed error. */
async function choose(pref: BackendPreference, gpu: GPU | undefined): Promise<BackendChoice> {
  const chosen = await chooseBackend(pref, gpu);
  if (pref !== 'webgpu' || chosen.backend === 'webgpu') return chosen;
  return { backend: 'webgpu', reason: 'WebGPU engine, as selected' };
}

const messageOf = (e: unknown): string => (e instanceof Error ? e.message : String(e));

/** The failures that mean "this engine cannot run here"; a bad option or model is not one of them. */
function cannotStart(e: unknown): boolean {
  return e instanceof EngineStartError || e instanceof NoAdapterError || e instanceof WebGPUUnavailableError;
}

async function createOn(backend: 'webgpu' | 'cpu', loaded: LoadedModel, options: CreateEngineOptions, gpu: GPU | undefined): Promise<AnyEngine> {
  if (backend === 'cpu') return createCpu(loaded, options);
  if (options.device) return createGpu(() => GpuEngine.create(loaded.model, options));
  const lease = await leaseSharedDevice(gpu);
  return createGpu(() => GpuEngine.create(loaded.model, { ...options, lease }));
}

/** The WebGPU engine; what its device throws at start-up (buffers, pipelines) is an EngineStartError. */
async function createGpu(create: () => Promise<GpuEngine>): Promise<GpuEngine> {
  try {
    return await create();
  } catch (e) {
    if (e instanceof NcaError) throw e;
    throw new EngineStartError('webgpu', `the WebGPU engine could not start: ${messageOf(e)}`, { cause: e });
  }
}

function createCpu(loaded: LoadedModel, options: EngineOptions): Promise<CpuEngine> {
  if (!loaded.onnx) throw new OnnxMissingError(`model ${loaded.model.name} has no field.onnx, which the CPU engine needs`);
  return CpuEngine.create(loaded.model, loaded.onnx, options);
}
