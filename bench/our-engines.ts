import { CpuEngine } from '../src/cpu/cpu-engine.js';
import { GpuEngine } from '../src/gpu/gpu-engine.js';
import type { NcaModel } from '../src/model.js';
import { budgetFor, type Row, SIZES, SOLVERS, stepsPerSecond } from './measure.js';

// Steps per second of our two engines, in whatever environment this module runs in.

export async function benchOurEngines(
  env: string,
  model: NcaModel,
  onnx: Uint8Array,
  device: GPUDevice | undefined,
  report: (row: Row) => void,
  sizes: readonly number[] = SIZES,
): Promise<void> {
  // Pipelines depend only on the model, and are cached per device (GPU) or module
  // (ORT wasm), so only the first measurement of each engine needs a warm-up step.
  let first = true;
  for (const size of sizes) {
    for (const solver of SOLVERS) {
      if (device) {
        const gpu = await GpuEngine.create(model, { width: size, height: size, solver, device });
        try {
          report({ env, engine: 'ours: WGSL engine', solver, size, stepsPerSecond: await stepsPerSecond((n) => gpu.step(n), budgetFor(size), 4096, first) });
        } finally {
          gpu.destroy();
        }
      }
      const cpu = await CpuEngine.create(model, onnx, { width: size, height: size, solver });
      try {
        report({ env, engine: 'ours: CPU engine (ORT wasm + TS stages)', solver, size, stepsPerSecond: await stepsPerSecond((n) => cpu.step(n), budgetFor(size), 4096, first) });
      } finally {
        cpu.destroy();
      }
      first = false;
    }
  }
}
