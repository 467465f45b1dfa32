import type { EmbeddedPair } from './pairs.js';
import type { Tableau } from './tableaux.js';

// One explicit Runge-Kutta step, as data. Both engines run the same plan through
// runSteps(); they only supply the two primitives (a field evaluation, a linear
// combination), so no engine carries its own copy of the solver logic.

/** A weighted term dt * coef * k[stage] of a linear combination. */
export interface Term {
  readonly stage: number;
  readonly coef: number;
}

export type StepOp =
  /** k[stage] = f(input); input is the current state, the stage buffer or (an FSAL pair's last stage) the new state. */
  | { readonly kind: 'field'; readonly input: 'state' | 'stage' | 'next'; readonly stage: number }
  /** target = state + dt * sum(coef * k[stage]); 'next' is the state after the step. */
  | { readonly kind: 'combine'; readonly target: 'stage' | 'next'; readonly terms: readonly Term[] };

export interface StepPlan {
  readonly tableau: Tableau;
  readonly stages: number;
  readonly ops: readonly StepOp[];
  /** Number of combine ops, so engines can allocate one parameter block each. */
  readonly combines: number;
  /** An embedded pair's plan (planPair): its error weights and FSAL; absent for a fixed-step solver. */
  readonly adaptive?: AdaptivePlan;
}

export interface AdaptivePlan {
  readonly pair: EmbeddedPair;
  /** The error estimate dt * sum_i e_i k_i as terms (zero weights skipped). */
  readonly error: readonly Term[];
  /** First same as last: the last stage's input is 'next' and its k is f(next), the next step's k[0]. */
  readonly fsal: boolean;
}

/** Stage inputs y + dt * sum_j a_ij k_j, field evaluations, then y + dt * sum_i b_i k_i; zero coefficients skipped. */
export function planStep(tableau: Tableau): StepPlan {
  const ops: StepOp[] = [];
  const stages = tableau.b.length;
  for (let i = 0; i < stages; i++) {
    const row = tableau.a[i] ?? [];
    const terms = nonZero(row.slice(0, i));
    if (terms.length === 0) {
      ops.push({ kind: 'field', input: 'state', stage: i });
    } else {
      ops.push({ kind: 'combine', target: 'stage', terms });
      ops.push({ kind: 'field', input: 'stage', stage: i });
    }
  }
  ops.push({ kind: 'combine', target: 'next', terms: nonZero(tableau.b) });
  return { tableau, stages, ops, combines: ops.filter((o) => o.kind === 'combine').length };
}

/**
 * An embedded pair's attempt, by the same rules as planStep: the stages, then y + dt * sum b_i k_i
 * into 'next'. For an FSAL pair the last stage's input is that sum itself (a's last row is b),
 * so it is written to 'next' and its field evaluated there, and there is no final combination.
 * The error estimate is left to the engine (EngineBackend.attempt), with plan.adaptive.error.
 */
export function planPair(pair: EmbeddedPair): StepPlan {
  const { tableau, fsal } = pair;
  const ops: StepOp[] = [];
  const stages = tableau.b.length;
  for (let i = 0; i < stages; i++) {
    const row = tableau.a[i] ?? [];
    const terms = nonZero(row.slice(0, i));
    const last = fsal && i === stages - 1;
    if (terms.length === 0) {
      ops.push({ kind: 'field', input: 'state', stage: i });
    } else {
      ops.push({ kind: 'combine', target: last ? 'next' : 'stage', terms });
      ops.push({ kind: 'field', input: last ? 'next' : 'stage', stage: i });
    }
  }
  if (!fsal) ops.push({ kind: 'combine', target: 'next', terms: nonZero(tableau.b) });
  return { tableau, stages, ops, combines: ops.filter((o) => o.kind === 'combine').length, adaptive: { pair, error: nonZero(pair.e), fsal } };
}

function nonZero(coefs: readonly number[]): Term[] {
  const terms: Term[] = [];
  coefs.forEach((coef, stage) => {
    if (coef !== 0) terms.push({ stage, coef });
  });
  return terms;
}

/**
 * What an engine supplies to run a plan. A method may return a promise (the CPU
 * engine's field is an async onnxruntime call); when none does, runSteps stays
 * synchronous, which lets the WebGPU engine encode many steps into one submission.
 */
export interface StepBackend {
  field(op: Extract<StepOp, { kind: 'field' }>, opIndex: number): void | Promise<void>;
  combine(op: Extract<StepOp, { kind: 'combine' }>, opIndex: number): void | Promise<void>;
  /** The 'next' buffer becomes the state (ping-pong swap). */
  endStep(): void;
}

/**
 * Runs the ops of one attempt of an adaptive plan, from op `first` (1 skips the first stage's
 * field when k[0] = f(state) is known), without endStep: the caller accepts or rejects it.
 * Synchronous unless a backend call returns a promise, like runSteps.
 */
export function runAttempt(plan: StepPlan, backend: Omit<StepBackend, 'endStep'>, first: number): void | Promise<void> {
  for (let i = first; i < plan.ops.length; i++) {
    const op = plan.ops[i];
    if (op === undefined) continue;
    const pending = op.kind === 'field' ? backend.field(op, i) : backend.combine(op, i);
    if (pending !== undefined) return pending.then(() => runAttempt(plan, backend, i + 1));
  }
  return undefined;
}

/** Runs `count` steps of `plan`; synchronous unless a backend call returns a promise. */
export function runSteps(plan: StepPlan, count: number, backend: StepBackend): void | Promise<void> {
  return resume(plan, backend, count, 0, 0);
}

function resume(plan: StepPlan, backend: StepBackend, count: number, step: number, opIndex: number): void | Promise<void> {
  for (let s = step; s < count; s++) {
    for (let i = s === step ? opIndex : 0; i < plan.ops.length; i++) {
      const op = plan.ops[i];
      if (op === undefined) continue;
      const pending = op.kind === 'field' ? backend.field(op, i) : backend.combine(op, i);
      if (pending !== undefined) {
        return pending.then(() => {
          const nextOp = i + 1;
          if (nextOp === plan.ops.length) {
            backend.endStep();
            return resume(plan, backend, count, s + 1, 0);
          }
          return resume(plan, backend, count, s, nextOp);
        });
      }
    }
    backend.endStep();
  }
  return undefined;
}
