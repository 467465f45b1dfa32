import { GpuEngine } from '../src/gpu/gpu-engine.js';
import type { NcaModel } from '../src/model/model.js';
import type { SolverName } from '../src/solvers/tableaux.js';
import { CPU_CONFIG_ROWS, type CpuConfig, EngineSlicer } from './cpu-configs.js';
import { budgetFor, type Row, SIZES, type SliceRunner, SOLVERS, stepsPerSecond } from './measure.js';

// Steps per second of our engines, in whatever environment this module runs in: the WGSL
// engine on its own, the CPU engine configurations as SliceRunners for measure.ts's interleave.

export async function benchWgslEngine(env: string, model: NcaModel, device: GPUDevice, report: (row: Row) => void, sizes: readonly number[] = SIZES): Promise<void> {
  // Pipelines depend only on the model and are cached per device, so only the first
  // measurement needs a warm-up step.
  let first = true;
  for (const size of sizes) {
    for (const solver of SOLVERS) {
      const gpu = await GpuEngine.create(model, { width: size, height: size, solver, device });
      try {
        report({ env, engine: 'ours: WGSL engine', solver, size, stepsPerSecond: await stepsPerSecond((n) => gpu.step(n), budgetFor(size), 4096, first) });
      } finally {
        gpu.destroy();
      }
      first = false;
    }
  }
}

/** A CPU engine configuration timed in this process (Node: every configuration shares it). */
export function inProcessRunner(env: string, config: CpuConfig, model: NcaModel, onnx: Uint8Array, log?: (line: string) => void): SliceRunner {
  const slicer = new EngineSlicer(config, model, onnx);
  let said = false;
  return {
    env,
    engine: CPU_CONFIG_ROWS[config],
    async prepare(size, solver) {
      const ms = await slicer.prepare(size, solver as SolverName);
      if (!said) log?.(`  ${env} ${config}: threads ${slicer.threads}`);
      said = true;
      return ms;
    },
    slice: (ms, chunk) => slicer.slice(ms, chunk),
    dispose: () => Promise.resolve(slicer.dispose()),
  };
}
