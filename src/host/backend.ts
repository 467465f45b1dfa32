import { WebGPUUnavailableError } from '../errors.js';
import { type AcquiredDevice, acquireDevice, type DeviceLease, defaultGpu } from '../gpu/device.js';

// Which engine runs, and the one GPUDevice that every engine of a page shares (the demo's
// two comparison engines, every <noise-nca> element, any app's engines). createEngine uses
// this module, and so the demo and the widget do, through it.
//
// 'auto', the one meaning everywhere: the WebGPU engine on a hardware adapter; the CPU
// engine (onnxruntime-web wasm) when there is no WebGPU, no adapter, or only a software
// fallback adapter (isFallbackAdapter, e.g. SwiftShader in headless Chromium), where the
// CPU engine is about 10x faster. 'webgpu' forces the GPU engine (also on a fallback
// adapter) and fails with the typed error when there is none; 'cpu' forces the CPU engine.
// onnxruntime-web is imported only when a CPU engine is created (src/cpu/ort-field.ts).
//
// The shared device is reference counted by the engines themselves: an engine created on
// it takes a lease, and its destroy() gives the lease back; when the last lease is given
// back the device is destroyed and the next engine probes a new one. Callers follow no
// protocol.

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

interface Shared {
  readonly probe: Promise<GpuProbe>;
  leases: number;
  /** The probe found no device (set once it settles). */
  failed: boolean;
}

/** The shared device of each GPU object (navigator.gpu in a page; Dawn's GPU object in Node). */
const shared = new WeakMap<GPU, Shared>();

function sharedFor(gpu: GPU): Shared {
  let s = shared.get(gpu);
  if (s) return s;
  const entry: Shared = {
    leases: 0,
    failed: false,
    probe: acquireDevice(gpu, 'noise-nca shared device').then(
      (acquired): GpuProbe => {
        // A lost device is forgotten, so the next engine probes again.
        void acquired.device.lost.then(() => forget(gpu, entry));
        return { ok: true, gpu: acquired };
      },
      (e: unknown): GpuProbe => {
        entry.failed = true;
        return { ok: false, why: `WebGPU gave no adapter or device (${e instanceof Error ? e.message : String(e)})`, error: e };
      },
    ),
  };
  s = entry;
  shared.set(gpu, s);
  return s;
}

function forget(gpu: GPU, s: Shared): void {
  if (shared.get(gpu) === s) shared.delete(gpu);
}

function probeGpu(gpu: GPU | undefined): Promise<GpuProbe> {
  if (!gpu) {
    const error = new WebGPUUnavailableError('WebGPU is not available (no navigator.gpu)');
    return Promise.resolve({ ok: false, why: 'this browser has no WebGPU (navigator.gpu is missing)', error });
  }
  return sharedFor(gpu).probe;
}

/** Decides the engine for a preference without creating one (probes the shared device). */
export async function chooseBackend(pref: BackendPreference, gpu: GPU | undefined = defaultGpu()): Promise<BackendChoice> {
  if (pref === 'cpu') return { backend: 'cpu', reason: 'CPU engine (onnxruntime-web wasm), as selected' };
  const p = await probeGpu(gpu);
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
 * A lease on the shared device of `gpu`; throws the typed error when there is none. The
 * count is taken before the probe resolves, so a lease given back meanwhile cannot
 * destroy the device this one is about to get.
 */
export async function leaseSharedDevice(gpu: GPU | undefined = defaultGpu()): Promise<DeviceLease> {
  if (!gpu) throw new WebGPUUnavailableError('WebGPU is not available (no navigator.gpu)');
  const s = sharedFor(gpu);
  s.leases++;
  const p = await s.probe;
  if (!p.ok) {
    s.leases--;
    throw p.error;
  }
  let held = true;
  return {
    device: p.gpu.device,
    adapterName: p.gpu.adapterName,
    release: () => {
      if (!held) return;
      held = false;
      s.leases--;
      if (s.leases > 0) return;
      forget(gpu, s);
      p.gpu.device.destroy();
    },
  };
}

/**
 * Forgets a probe of `gpu` that found no device, so the next lease asks for an adapter
 * again. A failed probe is otherwise kept (a page without WebGPU asks once, not once per
 * engine); recovery after a device loss calls this before each new attempt.
 */
export function forgetFailedProbe(gpu: GPU): void {
  const s = shared.get(gpu);
  if (s?.failed) forget(gpu, s);
}

/** Leases currently held on the shared device of `gpu` (for tests). */
export function sharedDeviceLeases(gpu: GPU): number {
  return shared.get(gpu)?.leases ?? 0;
}
