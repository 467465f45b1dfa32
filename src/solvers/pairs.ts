import { PAIR_COEFFICIENTS } from './coefficients.generated.js';
import { PAIR_NAMES, type PairName } from './names.js';
import type { Tableau } from './tableaux.js';

export { ENGINE_SOLVERS, type EngineSolver, isEngineSolver, isPairName, PAIR_NAMES, type PairName } from './names.js';

// The embedded Runge-Kutta pairs (adaptive solvers), generated from EMBEDDED_PAIRS of
// tools/train_py/nca_lab/tableaux.py (tests/ts/pairs.test.ts compares them with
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

/** The coefficients are Python's (nca_lab/tableaux.py), generated into coefficients.generated.ts. */
export const PAIRS: Readonly<Record<PairName, EmbeddedPair>> = Object.freeze(
  PAIR_NAMES.reduce(
    (all, name) => {
      const { a, b, c, order, bHat, e, embeddedOrder, fsal } = PAIR_COEFFICIENTS[name];
      const pair: EmbeddedPair = Object.freeze({ name, tableau: Object.freeze({ name, a, b, c, order }), bHat, e, order, embeddedOrder, fsal });
      return Object.assign(all, { [name]: pair });
    },
    {} as Record<PairName, EmbeddedPair>,
  ),
);
