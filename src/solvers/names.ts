import { PAIR_NAMES, SOLVER_NAMES } from './coefficients.generated.js';

// The names of every solver an engine runs: the fixed-step tableaux (tableaux.ts) and the
// embedded pairs (pairs.ts), in Python's order (nca_lab/tableaux.py, generated into
// coefficients.generated.ts). Here, apart from both, so that neither imports the other for a name.

export { PAIR_NAMES, SOLVER_NAMES };
export type SolverName = (typeof SOLVER_NAMES)[number];

export function isSolverName(v: unknown): v is SolverName {
  return typeof v === 'string' && (SOLVER_NAMES as readonly string[]).includes(v);
}

export type PairName = (typeof PAIR_NAMES)[number];

/** Every solver an engine runs: the fixed-step tableaux, then the adaptive pairs. */
export const ENGINE_SOLVERS = [...SOLVER_NAMES, ...PAIR_NAMES] as const;
export type EngineSolver = SolverName | PairName;

export function isPairName(v: unknown): v is PairName {
  return typeof v === 'string' && (PAIR_NAMES as readonly string[]).includes(v);
}

export function isEngineSolver(v: unknown): v is EngineSolver {
  return typeof v === 'string' && (ENGINE_SOLVERS as readonly string[]).includes(v);
}
