import type { PairName } from './names.js';
import type { Tableau } from './tableaux.js';

export { ENGINE_SOLVERS, type EngineSolver, isEngineSolver, isPairName, PAIR_NAMES, type PairName } from './names.js';

// The embedded Runge-Kutta pairs (adaptive solvers), identical to EMBEDDED_PAIRS of
// tools/train_py/nca_lab/solvers.py (tests/ts/pairs.test.ts compares them with
// tests/fixtures/adaptive.json). One set of stages gives two solutions; the higher-order
// one (b) is carried on, dt * sum_i e_i k_i with e = b - b_hat estimates the local error.

export interface EmbeddedPair {
  readonly name: PairName;
  /** The stages and the propagated (higher-order) weights b, as a tableau. */
  readonly tableau: Tableau;
  /** Weights of the embedded (lower-order) solution. */
  readonly bHat: readonly number[];
  /** Error weights b - b_hat, exact from the rationals (not the difference of the rounded floats). */
  readonly e: readonly number[];
  readonly order: number;
  readonly embeddedOrder: number;
  /** First same as last: a's last row is b, so the last stage's input is the new state. */
  readonly fsal: boolean;
}

/** c: the stage times as exact rationals (the row sums of a, not the sums of the rounded floats). */
function pair(
  name: PairName,
  rows: readonly (readonly number[])[],
  b: readonly number[],
  bHat: readonly number[],
  e: readonly number[],
  c: readonly number[],
  order: number,
  embeddedOrder: number,
): EmbeddedPair {
  const s = b.length;
  const a = Array.from({ length: s }, (_, i) => Array.from({ length: s }, (_, j) => rows[i]?.[j] ?? 0));
  const last = a[s - 1] ?? [];
  const fsal = b[s - 1] === 0 && last.every((x, j) => x === b[j]);
  return Object.freeze({ name, tableau: Object.freeze({ name, a, b, c, order }), bHat, e, order, embeddedOrder, fsal });
}

export const PAIRS: Readonly<Record<PairName, EmbeddedPair>> = Object.freeze({
  // Bogacki & Shampine (1989): 3rd order, embedded 2nd order, FSAL (4 stages, 3 evaluations a step).
  bs3: pair(
    'bs3',
    [[], [1 / 2], [0, 3 / 4], [2 / 9, 1 / 3, 4 / 9]],
    [2 / 9, 1 / 3, 4 / 9, 0],
    [7 / 24, 1 / 4, 1 / 3, 1 / 8],
    // e = b - b_hat: -5/72, 1/12, 1/9, -1/8.
    [-5 / 72, 1 / 12, 1 / 9, -1 / 8],
    [0, 1 / 2, 3 / 4, 1],
    3,
    2,
  ),
  // Dormand & Prince (1980), RK5(4)7M: 5th order, embedded 4th order, FSAL (7 stages, 6 evaluations a step).
  dopri5: pair(
    'dopri5',
    [
      [],
      [1 / 5],
      [3 / 40, 9 / 40],
      [44 / 45, -56 / 15, 32 / 9],
      [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
      [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
      [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
    ],
    [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0],
    [5179 / 57600, 0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40],
    // e = b - b_hat: 71/57600, 0, -71/16695, 71/1920, -17253/339200, 22/525, -1/40.
    [71 / 57600, 0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40],
    [0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1, 1],
    5,
    4,
  ),
});
