// The Butcher tableaux of every solver, identical to tools/train_py/nca_lab/solvers.py
// (tests/ts/tableaux.test.ts compares them with tests/fixtures/tableaux.json).

import type { PairName, SolverName } from './names.js';

export { isSolverName, SOLVER_NAMES, type SolverName } from './names.js';

export interface Tableau {
  /** A fixed-step solver, or an embedded pair's propagated solution (src/solvers/pairs.ts). */
  readonly name: SolverName | PairName;
  /** Strictly lower triangular, stages x stages. */
  readonly a: readonly (readonly number[])[];
  /** Weights of the final combination. */
  readonly b: readonly number[];
  /** Stage times (row sums of a); the NCA field is autonomous, so only for reference. */
  readonly c: readonly number[];
  /** Classical order of accuracy. */
  readonly order: number;
}

function tableau(name: SolverName, rows: readonly (readonly number[])[], b: readonly number[], order: number): Tableau {
  const s = b.length;
  const a = Array.from({ length: s }, (_, i) => Array.from({ length: s }, (_, j) => rows[i]?.[j] ?? 0));
  const c = a.map((row) => row.reduce((x, y) => x + y, 0));
  return Object.freeze({ name, a, b, c, order });
}

export const TABLEAUX: Readonly<Record<SolverName, Tableau>> = Object.freeze({
  euler: tableau('euler', [[]], [1], 1),
  // Heun's method is the "improved Euler" (ImE) of the paper.
  heun: tableau('heun', [[], [1]], [1 / 2, 1 / 2], 2),
  midpoint: tableau('midpoint', [[], [1 / 2]], [0, 1], 2),
  ralston: tableau('ralston', [[], [2 / 3]], [1 / 4, 3 / 4], 2),
  ssprk3: tableau('ssprk3', [[], [1], [1 / 4, 1 / 4]], [1 / 6, 1 / 6, 2 / 3], 3),
  rk4: tableau('rk4', [[], [1 / 2], [0, 1 / 2], [0, 0, 1]], [1 / 6, 1 / 3, 1 / 3, 1 / 6], 4),
});
