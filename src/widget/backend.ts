import type { EngineOptions } from '../engine.js';
import { WebGPUUnavailableError } from '../errors.js';
import { type AnyEngine, createEngine } from '../factory.js';
import { type AcquiredDevice, acquireDevice, defaultGpu } from '../gpu/device.js';
import type { LoadedModel } from '../load.js';

// Which engine a page runs, and the one GPUDevice every engine of the page shares
// (the demo's two comparison engines, every <noise-nca> element).
//
// 'auto' takes WebGPU on a hardware adapter. On a software fallback adapter
// (isFallbackAdapter, e.g. SwiftShader in headless Chromium) the CPU engine
// (onnxruntime-web wasm) is about 10x faster, so 'auto' takes the CPU there and says why;
// 'webgpu' forces the GPU engine anyway. onnxruntime-web is imported only when a CPU
// engine is created (src/cpu/ort-field.ts imports it dynamically).

export type BackendPreference = 'auto' | 'webgpu' | 'cpu';
export const BACKEND_PREFERENCES: readonly BackendPreference[] = ['auto', 'webgpu', 'cpu'];

export function isBackendPreference(v: unknown): v is BackendPreference {
  return typeof v === 'string' && (BACKEND_PREFERENCES as readonly string[]).includes(v);
}

export interface BackendChoice {
  readonly backend: 'webgpu' | 'cpu';
  /** One line for the page: which engine runs and why. */
  readonly reason: string;
}

/** why: one line for the page; error: the typed error (WebGPUUnavailableError, NoAdapterError) to rethrow. */
type GpuProbe = { readonly ok: true; readonly gpu: AcquiredDevice } | { readonly ok: false; readonly why: string; readonly error: unknown };

let probe: Promise<GpuProbe> | undefined;
let users = 0;

function probeGpu(): Promise<GpuProbe> {
  probe ??= acquireDevice(defaultGpu(), 'noise-nca shared device').then(
    (gpu): GpuProbe => {
      // A lost device is forgotten, so the next engine probes again.
      void gpu.device.lost.then(() => {
        probe = undefined;
      });
      return { ok: true, gpu };
    },
    (e: unknown): GpuProbe => {
      if (e instanceof WebGPUUnavailableError) return { ok: false, why: 'this browser has no WebGPU (navigator.gpu is missing)', error: e };
      return { ok: false, why: `WebGPU gave no adapter or device (${e instanceof Error ? e.message : String(e)})`, error: e };
    },
  );
  return probe;
}

/** Decides the engine for a preference without creating one. */
export async function chooseBackend(pref: BackendPreference): Promise<BackendChoice> {
  if (pref === 'cpu') return { backend: 'cpu', reason: 'CPU engine (onnxruntime-web wasm), as selected' };
  const p = await probeGpu();
  if (!p.ok) return { backend: 'cpu', reason: `CPU engine (onnxruntime-web wasm): ${p.why}` };
  if (pref === 'webgpu') return { backend: 'webgpu', reason: `WebGPU engine on ${p.gpu.adapterName}${p.gpu.fallback ? ' (software fallback adapter)' : ''}` };
  if (p.gpu.fallback) {
    return {
      backend: 'cpu',
      reason: `CPU engine (onnxruntime-web wasm): the WebGPU adapter (${p.gpu.adapterName}) is a software fallback, where the CPU engine is faster; choose WebGPU to use it anyway`,
    };
  }
  return { backend: 'webgpu', reason: `WebGPU engine on ${p.gpu.adapterName}` };
}

/**
 * Creates an engine of the chosen kind. GPU engines share the page's device; the device
 * is never destroyed by an engine. With `backend: 'webgpu'` asked for but unavailable
 * this throws rather than silently switching.
 */
export async function createSharedEngine(loaded: LoadedModel, backend: 'webgpu' | 'cpu', options: EngineOptions): Promise<AnyEngine> {
  if (backend === 'cpu') return createEngine(loaded, { ...options, backend: 'cpu' });
  const p = await probeGpu();
  if (!p.ok) throw p.error;
  return createEngine(loaded, { ...options, backend: 'webgpu', device: p.gpu.device });
}

/** Reference count of GPU users, so the shared device is released when the last goes. */
export function retainDevice(): void {
  users++;
}

export function releaseDevice(): void {
  users = Math.max(0, users - 1);
  if (users > 0 || !probe) return;
  const pending = probe;
  probe = undefined;
  void pending.then((p) => {
    if (p.ok) p.gpu.device.destroy();
  });
}
