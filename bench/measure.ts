// Timing helpers shared by the Node and browser benchmarks.

export interface Row {
  readonly env: string;
  readonly engine: string;
  readonly solver: string;
  readonly size: number;
  readonly stepsPerSecond: number;
  readonly note?: string;
  /** The interleaved comparison's slices (steps/s), in round order: its row is their median. */
  readonly samples?: readonly number[];
}

/**
 * Runs `chunk(n)` (which takes n steps and resolves when they are done), after one
 * warm-up step when `warmup` (pipeline compilation), doubling n until `budgetMs` is
 * spent; returns steps per second over the timed part.
 */
export async function stepsPerSecond(chunk: (n: number) => Promise<void>, budgetMs: number, maxSteps: number, warmup = true): Promise<number> {
  if (warmup) await chunk(1);
  let steps = 0;
  let n = 1;
  const t0 = performance.now();
  let elapsed = 0;
  while (elapsed < budgetMs && steps < maxSteps) {
    const k = Math.min(n, maxSteps - steps);
    await chunk(k);
    steps += k;
    n *= 2;
    elapsed = performance.now() - t0;
  }
  return (steps * 1000) / elapsed;
}

export const SIZES = [64, 128, 256] as const;
export const SOLVERS = ['euler', 'heun', 'rk4'] as const;

/** Time budget per cell, shorter at 256 where one step is slow in software. */
export function budgetFor(size: number): number {
  return size >= 256 ? 1200 : 1500;
}

/** The median of a non-empty list. */
export function median(xs: readonly number[]): number {
  const s = [...xs].sort((a, b) => a - b);
  const m = s.length >> 1;
  return s.length % 2 === 1 ? (s[m] as number) : ((s[m - 1] as number) + (s[m] as number)) / 2;
}

/** One timed slice of a CPU engine configuration, in the same environment as the others. */
export interface SliceRunner {
  /** Row name, e.g. 'ours: CPU engine (ORT wasm build, 2 threads)'. */
  readonly engine: string;
  readonly env: string;
  readonly note?: string;
  /** Creates the engine for a grid and solver and takes one warm-up step; resolves to ms per step. */
  prepare(size: number, solver: string): Promise<number>;
  /** Steps in chunks of `chunk` until `ms` have passed; resolves to steps/s over the slice. */
  slice(ms: number, chunk: number): Promise<number>;
  dispose(): Promise<void>;
}

export interface InterleaveOptions {
  readonly sizes: readonly number[];
  readonly rounds: number;
  /** Per slice; more at 256 where one step is slow. */
  readonly sliceMs: (size: number) => number;
  readonly log?: (line: string) => void;
}

/**
 * Times several configurations fairly on a loaded machine: for each grid and solver, every
 * runner gets `rounds` slices, taken in turn (the order rotates each round), so load that
 * comes and goes hits them all alike; each row is the median of its slices.
 */
export async function interleave(runners: readonly SliceRunner[], options: InterleaveOptions, report: (row: Row) => void): Promise<void> {
  for (const size of options.sizes) {
    for (const solver of SOLVERS) {
      const chunks: number[] = [];
      try {
        for (const r of runners) {
          const msPerStep = await r.prepare(size, solver);
          // A chunk of about a quarter slice, so the per-call divergence check stays negligible.
          chunks.push(Math.max(1, Math.floor(options.sliceMs(size) / 4 / Math.max(msPerStep, 0.01))));
        }
        const samples: number[][] = runners.map(() => []);
        for (let round = 0; round < options.rounds; round++) {
          for (let j = 0; j < runners.length; j++) {
            const i = (j + round) % runners.length;
            const rate = await (runners[i] as SliceRunner).slice(options.sliceMs(size), chunks[i] as number);
            (samples[i] as number[]).push(rate);
          }
        }
        runners.forEach((r, i) => {
          const s = samples[i] as number[];
          options.log?.(`    ${r.env} ${r.engine} ${solver}@${size} slices: ${s.map((x) => x.toFixed(1)).join(' ')}`);
          report({ env: r.env, engine: r.engine, solver, size, stepsPerSecond: median(s), samples: s, ...(r.note ? { note: r.note } : {}) });
        });
      } finally {
        for (const r of runners) await r.dispose();
      }
    }
  }
}

/** Slice length of the interleaved CPU comparison: short, so that adjacent slices see the same load. */
export function sliceMsFor(size: number): number {
  return size >= 256 ? 600 : size >= 128 ? 250 : 150;
}
