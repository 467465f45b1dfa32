// Timing helpers shared by the Node and browser benchmarks.

export interface Row {
  readonly env: string;
  readonly engine: string;
  readonly solver: string;
  readonly size: number;
  readonly stepsPerSecond: number;
  readonly note?: string;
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
