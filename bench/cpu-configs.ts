import type { NcaEngine } from '../src/engine/engine.js';
import type { NcaModel } from '../src/model/model.js';
import type { SolverName } from '../src/solvers/tableaux.js';

// The CPU engine configurations `npm run bench` compares, interleaved (measure.ts):
// today's engine with one and with two wasm threads, and the engine as it was before
// the rewrite (bench/legacy-cpu/). onnxruntime-web fixes its thread count once per page (or
// process), so in Chromium each configuration runs in a page of its own (cpu-page.html).

export const CPU_CONFIGS = ['before', 'threads1', 'threads2'] as const;
export type CpuConfig = (typeof CPU_CONFIGS)[number];

export const CPU_CONFIG_ROWS: Record<CpuConfig, string> = {
  before: 'ours: legacy CPU engine (ORT all-in-one, 1 thread)',
  threads1: 'ours: CPU engine (ORT wasm build, 1 thread)',
  threads2: 'ours: CPU engine (ORT wasm build, 2 threads)',
};

export function isCpuConfig(s: string): s is CpuConfig {
  return (CPU_CONFIGS as readonly string[]).includes(s);
}

async function createConfig(config: CpuConfig, model: NcaModel, onnx: Uint8Array, size: number, solver: SolverName): Promise<NcaEngine> {
  const options = { width: size, height: size, solver };
  if (config === 'before') {
    const { LegacyCpuEngine } = await import('./legacy-cpu/cpu-engine.js');
    return LegacyCpuEngine.create(model, onnx, options);
  }
  const { CpuEngine } = await import('../src/cpu/cpu-engine.js');
  return CpuEngine.create(model, onnx, { ...options, cpuThreads: config === 'threads2' ? 2 : 1 });
}

/** One configuration's engine, one grid and solver at a time (the in-page half of a SliceRunner). */
export class EngineSlicer {
  private engine: NcaEngine | undefined;
  /** The thread count and reason of the last engine made (the 'before' engine: always one). */
  threads = '';

  constructor(
    readonly config: CpuConfig,
    private readonly model: NcaModel,
    private readonly onnx: Uint8Array,
  ) {}

  /** Creates the engine and takes two warm-up steps (compilation); resolves to the ms of the second. */
  async prepare(size: number, solver: SolverName): Promise<number> {
    this.dispose();
    const engine = await createConfig(this.config, this.model, this.onnx, size, solver);
    this.engine = engine;
    const t = (engine as { threads?: { count: number; reason: string } }).threads;
    this.threads = t ? `${t.count}: ${t.reason}` : '1: onnxruntime-web all-in-one build, numThreads 1';
    await engine.step(1);
    const t0 = performance.now();
    await engine.step(1);
    return performance.now() - t0;
  }

  async slice(ms: number, chunk: number): Promise<number> {
    const engine = this.engine;
    if (!engine) throw new Error('slice before prepare');
    let steps = 0;
    let elapsed = 0;
    const t0 = performance.now();
    do {
      await engine.step(chunk);
      steps += chunk;
      elapsed = performance.now() - t0;
    } while (elapsed < ms);
    return (steps * 1000) / elapsed;
  }

  dispose(): void {
    this.engine?.destroy();
    this.engine = undefined;
  }
}
