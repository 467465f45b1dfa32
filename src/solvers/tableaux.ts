// The Butcher tableaux of every solver, generated from tools/train_py/nca_lab/tableaux.py
// (tests/ts/tableaux.test.ts compares them with tests/fixtures/tableaux.json as well).

import { TABLEAU_COEFFICIENTS } from './coefficients.generated.js';
import { type PairName, SOLVER_NAMES, type SolverName } from './names.js';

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

/** The coefficients are Python's (nca_lab/tableaux.py), generated into coefficients.generated.ts. */
export const TABLEAUX: Readonly<Record<SolverName, Tableau>> = Object.freeze(
  SOLVER_NAMES.reduce((all, name) => Object.assign(all, { [name]: Object.freeze({ name, ...TABLEAU_COEFFICIENTS[name] }) }), {} as Record<SolverName, Tableau>),
);
