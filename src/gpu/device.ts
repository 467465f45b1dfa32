import { NoAdapterError, WebGPUUnavailableError } from '../errors.js';

// The one capability boundary: everything GPU-related starts here, and every way it can
// fail is a typed error the factory can fall back on.

/** navigator.gpu where it exists (pages, workers); undefined elsewhere (plain Node). */
export function defaultGpu(): GPU | undefined {
  const nav = (globalThis as { navigator?: { gpu?: GPU } }).navigator;
  return nav?.gpu;
}

export interface AcquiredDevice {
  readonly device: GPUDevice;
  readonly adapterName: string;
  /** A software fallback adapter (e.g. SwiftShader), where the CPU engine is faster. */
  readonly fallback: boolean;
}

/** Requests an adapter and a device with the storage limits the engine can use. */
/** A use of the page's shared device (src/host/backend.ts leases it); release() gives it back (idempotent). */
export interface DeviceLease {
  readonly device: GPUDevice;
  readonly adapterName: string;
  release(): void;
}

export async function acquireDevice(gpu: GPU | undefined = defaultGpu(), label = 'nca device'): Promise<AcquiredDevice> {
  if (!gpu) throw new WebGPUUnavailableError('WebGPU is not available (no navigator.gpu)');
  let adapter: GPUAdapter | null;
  try {
    adapter = await gpu.requestAdapter();
  } catch (e) {
    throw new NoAdapterError(`requestAdapter failed: ${e instanceof Error ? e.message : String(e)}`);
  }
  if (!adapter) throw new NoAdapterError('requestAdapter returned no adapter');
  try {
    const device = await adapter.requestDevice({
      label,
      requiredLimits: {
        maxStorageBufferBindingSize: adapter.limits.maxStorageBufferBindingSize,
        maxBufferSize: adapter.limits.maxBufferSize,
      },
    });
    return { device, adapterName: adapterName(adapter.info), fallback: isFallback(adapter) };
  } catch (e) {
    throw new NoAdapterError(`requestDevice failed: ${e instanceof Error ? e.message : String(e)}`);
  }
}

export function adapterName(info: GPUAdapterInfo | undefined): string {
  if (!info) return 'unknown adapter';
  const parts = [info.vendor, info.architecture, info.device, info.description].filter((s) => typeof s === 'string' && s.length > 0);
  return parts.length > 0 ? parts.join(' / ') : 'unknown adapter';
}

/** GPUAdapterInfo.isFallbackAdapter, or the older GPUAdapter.isFallbackAdapter. */
function isFallback(adapter: GPUAdapter): boolean {
  const info = adapter.info as (GPUAdapterInfo & { isFallbackAdapter?: boolean }) | undefined;
  const legacy = (adapter as GPUAdapter & { isFallbackAdapter?: boolean }).isFallbackAdapter;
  return info?.isFallbackAdapter ?? legacy ?? false;
}
