// The names of every solver an engine runs: the fixed-step tableaux (tableaux.ts) and the
// embedded pairs (pairs.ts). Declared here, apart from both, so that neither imports the other
// for a name.

export const SOLVER_NAMES = ['euler', 'heun', 'midpoint', 'ralston', 'ssprk3', 'rk4'] as const;
export type SolverName = (typeof SOLVER_NAMES)[number];

export function isSolverName(v: unknown): v is SolverName {
  return typeof v === 'string' && (SOLVER_NAMES as readonly string[]).includes(v);
}

export const PAIR_NAMES = ['bs3', 'dopri5'] as const;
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
