import { existsSync } from 'node:fs';
import { describe, it } from 'vitest';
import { create, globals } from 'webgpu';

// Real WebGPU in Node through Dawn (npm `webgpu`) on a software Vulkan driver.
// Suites that need it are declared with describeGpu: without an adapter they fail, unless
// the person running the tests opts out with NCA_ALLOW_GPU_SKIP=1 (then they skip), so the
// suite can never pass with the WGSL engine silently untested.

/** The environment variable that lets GPU suites skip when no adapter can be had. */
export const ALLOW_GPU_SKIP = 'NCA_ALLOW_GPU_SKIP';

const ICDS = [
  // Mesa lavapipe (bookworm-backports' Mesa 25 is accepted by Dawn; Mesa 22 is refused).
  '/usr/share/vulkan/icd.d/lvp_icd.x86_64.json',
  // SwiftShader from Debian's chromium package.
  '/usr/lib/chromium/vk_swiftshader_icd.json',
];

export interface GpuHandle {
  gpu: GPU | undefined;
  adapter: GPUAdapter;
  adapterName: string;
}

let handle: Promise<GpuHandle | null> | undefined;
let unavailable = 'requestAdapter() returned null';

function pickIcd(): void {
  if (process.env['VK_ICD_FILENAMES']) return;
  const icd = ICDS.find((p) => existsSync(p));
  if (icd) process.env['VK_ICD_FILENAMES'] = icd;
}

/** Dawn's GPU object and an adapter, or null when this machine has none. */
export function getGpu(): Promise<GpuHandle | null> {
  handle ??= (async () => {
    pickIcd();
    Object.assign(globalThis, globals);
    const gpu = create([]);
    const adapter = await gpu.requestAdapter();
    if (!adapter) {
      unavailable = `requestAdapter() returned null (VK_ICD_FILENAMES=${process.env['VK_ICD_FILENAMES'] ?? 'unset'})`;
      return null;
    }
    const info = adapter.info;
    const adapterName = [info.vendor, info.architecture, info.device, info.description].filter((s) => s).join(' / ') || 'unknown';
    return { gpu, adapter, adapterName };
  })().catch((e: unknown) => {
    unavailable = `Dawn failed: ${String(e)}`;
    return null;
  });
  return handle;
}

/**
 * describe() for a suite that needs a WebGPU adapter. With one it runs `body`; without one
 * it is one failing test naming the cause, or, when NCA_ALLOW_GPU_SKIP=1, a skipped suite.
 */
export function describeGpu(name: string, gpu: GpuHandle | null, body: () => void): void {
  if (gpu) describe(name, () => body());
  else if (process.env[ALLOW_GPU_SKIP] === '1') describe.skip(name, () => body());
  else {
    const why = unavailable;
    describe(name, () => {
      it('has a WebGPU adapter', () => {
        throw new Error(`no WebGPU adapter: ${why}. Install a Vulkan driver (scripts/setup-browser.sh) or set ${ALLOW_GPU_SKIP}=1 to skip the GPU tests`);
      });
    });
  }
}

/** A fresh device (an adapter can create only one device, so each gets its own adapter). */
export async function newDevice(label: string): Promise<GPUDevice> {
  const h = await getGpu();
  const adapter = await h?.gpu?.requestAdapter();
  if (!adapter) throw new Error('no adapter');
  return adapter.requestDevice({ label });
}

/**
 * Drops the reference to Dawn's GPU object so Node can exit (dawn.node keeps the
 * process alive while it is reachable); call from afterAll after destroying devices.
 */
export async function releaseGpu(): Promise<void> {
  const h = await handle;
  if (h) h.gpu = undefined;
  handle = undefined;
}

/** Runs `body` under a validation error scope and fails if the GPU reported an error. */
export async function withValidation<T>(device: GPUDevice, body: () => Promise<T>): Promise<T> {
  device.pushErrorScope('validation');
  device.pushErrorScope('out-of-memory');
  // The scopes are popped whether or not body throws; a GPU error wins over body's error
  // (it is usually the cause) but names it.
  let result: T | undefined;
  let failure: { error: unknown } | undefined;
  try {
    result = await body();
  } catch (error) {
    failure = { error };
  }
  const oom = await device.popErrorScope();
  const validation = await device.popErrorScope();
  const err = validation ?? oom;
  if (err) throw new Error(`GPU error: ${err.message}${failure ? ` (body threw: ${String(failure.error)})` : ''}`);
  if (failure) throw failure.error;
  return result as T;
}

/**
 * `gpu` whose adapters report `isFallbackAdapter` as given (a test adapter info), so a test
 * sees 'auto' decide for a software or a hardware adapter whatever this machine has.
 */
export function withFallbackFlag(gpu: GPU, isFallbackAdapter: boolean): GPU {
  const requestAdapter = async (options?: GPURequestAdapterOptions): Promise<GPUAdapter | null> => {
    const adapter = await gpu.requestAdapter(options);
    if (!adapter) return null;
    const info = { vendor: 'test', architecture: isFallbackAdapter ? 'software' : 'hardware', device: '', description: 'fallback flag set by the test', isFallbackAdapter };
    return new Proxy(adapter, {
      get: (target, key) => {
        if (key === 'info') return info;
        const v: unknown = Reflect.get(target, key, target);
        return typeof v === 'function' ? v.bind(target) : v;
      },
    });
  };
  return { requestAdapter, getPreferredCanvasFormat: () => gpu.getPreferredCanvasFormat(), wgslLanguageFeatures: gpu.wgslLanguageFeatures } as GPU;
}
