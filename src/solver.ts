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
  /** k[stage] = f(input); input is the current state or the stage buffer. */
  | { readonly kind: 'field'; readonly input: 'state' | 'stage'; readonly stage: number }
  /** target = state + dt * sum(coef * k[stage]); 'next' is the state after the step. */
  | { readonly kind: 'combine'; readonly target: 'stage' | 'next'; readonly terms: readonly Term[] };

export interface StepPlan {
  readonly tableau: Tableau;
  readonly stages: number;
  readonly ops: readonly StepOp[];
  /** Number of combine ops, so engines can allocate one parameter block each. */
  readonly combines: number;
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
