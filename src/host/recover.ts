import { DeviceLostError, NoAdapterError, WebGPUUnavailableError } from '../errors.js';
import { defaultGpu } from '../gpu/device.js';
import type { LoadedModel } from '../load/load.js';
import { forgetFailedProbe } from './backend.js';
import { type AnyEngine, type CreateEngineOptions, createEngine } from './factory.js';
import { delayBefore, type RecoveryPlan } from './recovery-policy.js';

// After a device loss: a new engine for the same model and settings, on a fresh shared
// WebGPU device when one can be had within the plan's attempts, else the CPU engine. The
// caller carries its settings (solver, dt, seed, spacing) in `options` and restores any
// state it kept with writeState.

export interface Recovered {
  readonly engine: AnyEngine;
  /** WebGPU attempts made (0 when the plan allowed none). */
  readonly attempts: number;
  /** The CPU engine stands in for WebGPU. */
  readonly fellBack: boolean;
  /** One line for the page: where the engine runs now and why. */
  readonly reason: string;
}

/** The failures that mean "no GPU device right now"; anything else is a real error. */
function noDevice(e: unknown): boolean {
  return e instanceof NoAdapterError || e instanceof WebGPUUnavailableError || e instanceof DeviceLostError;
}

const sleep = (ms: number): Promise<void> => new Promise((resolve) => setTimeout(resolve, ms));

/**
 * Recreates an engine lost with its device, on the shared device of `options.gpu` (default
 * navigator.gpu; `options.device`, a device of the caller's, is not reused). Throws the last "no device" error when WebGPU
 * could not be had and the model has no field.onnx for the CPU engine, and any other
 * error (a bad option) at once.
 */
export async function recreateEngine(loaded: LoadedModel, options: CreateEngineOptions, plan: RecoveryPlan, wait: (ms: number) => Promise<void> = sleep): Promise<Recovered> {
  const { device: _lost, ...settings } = options;
  const gpu = settings.gpu ?? defaultGpu();
  let last: unknown = new WebGPUUnavailableError('WebGPU was not tried again (too many device losses)');
  for (let i = 0; i < plan.gpuAttempts; i++) {
    const ms = delayBefore(plan, i);
    if (ms > 0) await wait(ms);
    // A probe that failed on the previous attempt would otherwise be answered from memory.
    if (gpu) forgetFailedProbe(gpu);
    try {
      const engine = await createEngine(loaded, { ...settings, backend: 'webgpu' });
      return { engine, attempts: i + 1, fellBack: false, reason: `WebGPU engine on a new device (attempt ${i + 1})` };
    } catch (e) {
      if (!noDevice(e)) throw e;
      last = e;
    }
  }
  if (!loaded.onnx) throw last;
  const engine = await createEngine(loaded, { ...settings, backend: 'cpu' });
  const why = last instanceof Error ? last.message : String(last);
  return { engine, attempts: plan.gpuAttempts, fellBack: true, reason: `CPU engine (onnxruntime-web wasm): the GPU device was lost and no new one could be had (${why})` };
}
