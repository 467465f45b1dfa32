import { existsSync } from 'node:fs';
import { create, globals } from 'webgpu';

// Real WebGPU in Node through Dawn (npm `webgpu`) on a software Vulkan driver.
// Tests that need it skip cleanly when no adapter can be had.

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
    if (!adapter) return null;
    const info = adapter.info;
    const adapterName = [info.vendor, info.architecture, info.device, info.description].filter((s) => s).join(' / ') || 'unknown';
    return { gpu, adapter, adapterName };
  })().catch(() => null);
  return handle;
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
