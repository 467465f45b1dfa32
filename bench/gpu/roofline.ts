import type { SolverName } from '../../src/index.js';

// The arithmetic the fp32 roofline fraction of scripts/gpu/bench-wgsl.sh is measured against.

/**
 * Default fp32 peak: the NVIDIA H100 SXM5's non-tensor fp32 rate, 132 SMs x 128 fp32 lanes x
 * 2 FLOP (FMA) x 1.98 GHz boost = 66.9 TFLOP/s; NVIDIA's H100 datasheet lists 67 TFLOPS FP32
 * for SXM (51 for PCIe). The lent machine reports "H100 80GB HBM3", the SXM5 part. Override
 * with --peak-tflops or NCA_PEAK_TFLOPS for another card.
 */
export const H100_SXM_FP32_TFLOPS = 66.9;

/** Field evaluations per step of each benchmarked solver (its number of stages). */
export const EVALS_PER_STEP = { euler: 1, heun: 2, rk4: 4 } as const satisfies Partial<Record<SolverName, number>>;
export type BenchSolver = keyof typeof EVALS_PER_STEP;
export const BENCH_SOLVERS = Object.keys(EVALS_PER_STEP) as BenchSolver[];

/**
 * FLOP per cell of one field evaluation f(s) = W2 . relu(W1 . perc(s) + b1), multiply and add
 * counted apart: W1 is 2 * 4C * hidden, W2 is 2 * hidden * C, bias and ReLU 2 * hidden, and the
 * four 3x3 stencils (identity, Sobel x and y, Laplacian) about 40 per channel. For the golden
 * model (C = 12, hidden = 96) this is 12,192: the ~12.2 kFLOP counted for the CPU engine's rewrite. The stage
 * combinations of multi-stage solvers are memory traffic and not counted.
 */
export function fieldFlopsPerCell(channels: number, hidden: number): number {
  return 2 * 4 * channels * hidden + 2 * hidden * channels + 2 * hidden + 40 * channels;
}

/** Sustained FLOP/s of the field at `stepsPerSecond` on a size x size grid. */
export function fieldFlopsPerSecond(stepsPerSecond: number, solver: BenchSolver, size: number, flopsPerCell: number): number {
  return stepsPerSecond * EVALS_PER_STEP[solver] * size * size * flopsPerCell;
}

/** The peak in TFLOP/s: a positive number from the flag, else the environment, else the H100's. */
export function peakTflops(flag: string | undefined, env: string | undefined): number {
  const text = flag ?? env;
  if (text === undefined || text === '') return H100_SXM_FP32_TFLOPS;
  const value = Number(text);
  if (!Number.isFinite(value) || value <= 0) throw new RangeError(`peak TFLOP/s must be a positive number, got ${JSON.stringify(text)}`);
  return value;
}
