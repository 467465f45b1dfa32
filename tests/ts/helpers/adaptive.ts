import { join } from 'node:path';
import type { NcaEngine } from '../../../src/engine/engine.js';
import { decodeFloat32 } from '../../../src/model/base64.js';
import { type AdaptiveBackend, advanceAdaptive } from '../../../src/solvers/adaptive.js';
import { DEFAULT_TOLERANCE, type Decision, type StepSizer } from '../../../src/solvers/controller.js';
import { PAIRS, type PairName } from '../../../src/solvers/pairs.js';
import { FIXTURES, readGoldenFolder } from './fixtures.js';
import { decodeGoldenHeader, type GoldenHeader, type RawGoldenHeader } from './golden-format.js';

// tests/fixtures/golden-adaptive (tests/fixtures/README.md, "Adaptive solvers") and the two
// ways the engines are held to it: their own controller, and a replay of the recorded attempts.

/**
 * What the engines are held to on golden-adaptive, and why:
 * - errorRel: each attempt's error norm, replayed at the recorded dts, within 5e-4 relative.
 *   The estimate dt * sum_i e_i k_i is a small difference of large sums (sum_i e_i = 0; it is
 *   1e-3 to 1e-2 of its terms here): PyTorch forms it in float32, term by term, the engines in
 *   doubles (CPU) or float32 in another order (GPU), so float32 rounding of the terms (~6e-8
 *   relative) is amplified 100 to 1000 times; measured 3e-5 to 1.2e-4.
 * - dtRel: the accepted dts the engine's own controller chooses, within 1e-4 relative (the
 *   controller's factor is err^(-1/(q+1)), which divides the norm's relative error by 3 to 5;
 *   measured 1e-5 to 2.5e-5); the rejections before each accepted step equal.
 * - state: max abs error 1e-4 against the final state, as the fixed-step fixtures (measured
 *   about 2e-7 replayed, 3e-6 with the engine's own dts).
 */
export const ADAPTIVE_TOLERANCES = { errorRel: 5e-4, dtRel: 1e-4, state: 1e-4 } as const;

export interface AdaptiveAttempt {
  readonly dt: number;
  readonly error: number;
}

export interface AdaptiveStep extends AdaptiveAttempt {
  readonly t: number;
  readonly rejected: readonly AdaptiveAttempt[];
}

export interface AdaptiveCase {
  readonly solver: PairName;
  readonly rtol: number;
  readonly atol: number;
  readonly firstDt: number;
  readonly firstDtGiven: boolean;
  readonly steps: readonly AdaptiveStep[];
  readonly evaluations: number;
  readonly state: Float32Array;
  readonly title: string;
}

export interface AdaptiveGolden extends GoldenHeader {
  readonly cases: readonly AdaptiveCase[];
}

interface RawCase {
  solver: PairName;
  rtol: number;
  atol: number;
  first_dt: number;
  first_dt_given: boolean;
  steps: AdaptiveStep[];
  evaluations: number;
  state: string;
}

export function loadAdaptiveGolden(): AdaptiveGolden {
  const { raw, model, onnx } = readGoldenFolder<RawGoldenHeader & { cases: RawCase[] }>(join(FIXTURES, 'golden-adaptive'));
  const header = decodeGoldenHeader(raw, model, onnx);
  const n = header.initial.length;
  return {
    ...header,
    cases: raw.cases.map((c, i) => ({
      solver: c.solver,
      rtol: c.rtol,
      atol: c.atol,
      firstDt: c.first_dt,
      firstDtGiven: c.first_dt_given,
      steps: c.steps,
      evaluations: c.evaluations,
      state: decodeFloat32(c.state, n, `cases[${i}].state`),
      title: `${c.solver} rtol=${c.rtol} atol=${c.atol}${c.first_dt_given ? ` first dt ${c.first_dt}` : ''}`,
    })),
  };
}

export interface ControllerRun {
  /** Accepted dt of each step. */
  readonly dts: number[];
  /** Rejected attempts just before each accepted step. */
  readonly rejected: number[];
  readonly state: Float32Array;
}

/** The engine's own controller on a case: 8 x step(1), the stats read after each. */
export async function runController(engine: NcaEngine, seed: number, c: AdaptiveCase): Promise<ControllerRun> {
  await engine.reset(seed);
  engine.setSolver(c.solver);
  engine.setTolerance({ rtol: c.rtol, atol: c.atol, firstDt: c.firstDtGiven ? c.firstDt : undefined });
  const dts: number[] = [];
  const rejected: number[] = [];
  let before = 0;
  for (let i = 0; i < c.steps.length; i++) {
    await engine.step(1);
    const s = engine.adaptive;
    if (!s) throw new Error('no adaptive stats');
    dts.push(s.dt);
    rejected.push(s.rejected - before);
    before = s.rejected;
  }
  return { dts, rejected, state: await engine.readState() };
}

/** Replays the recorded attempts (the fixed sequence of dts and decisions), recording the error norms. */
class ScriptedSizer implements StepSizer {
  readonly errors: number[] = [];
  private i = 0;
  constructor(private readonly attempts: readonly (AdaptiveAttempt & { readonly accepted: boolean })[]) {}
  next(): number | undefined {
    const a = this.attempts[this.i];
    if (!a) throw new Error('replay ran past the recorded attempts');
    return Math.fround(a.dt);
  }
  start(): void {}
  decide(_h: number, err: number): Decision {
    this.errors.push(err);
    const a = this.attempts[this.i++];
    return { accepted: a?.accepted ?? false };
  }
}

/** The recorded attempts in order, each with its decision. */
export function attemptsOf(c: AdaptiveCase): (AdaptiveAttempt & { readonly accepted: boolean })[] {
  return c.steps.flatMap((s) => [...s.rejected.map((r) => ({ ...r, accepted: false })), { dt: s.dt, error: s.error, accepted: true }]);
}

/** Replays a case on a backend already holding the initial state and the pair's plan; the error norm of every attempt. */
export async function replay(backend: AdaptiveBackend, c: AdaptiveCase): Promise<number[]> {
  const sizer = new ScriptedSizer(attemptsOf(c));
  const run = await advanceAdaptive(backend, sizer, PAIRS[c.solver], { ...DEFAULT_TOLERANCE, rtol: c.rtol, atol: c.atol }, c.steps.length, 'none');
  if (run.failure) throw run.failure;
  return sizer.errors;
}

export function maxRelDiff(a: readonly number[], b: readonly number[]): number {
  if (a.length !== b.length) return Number.POSITIVE_INFINITY;
  return Math.max(0, ...a.map((x, i) => Math.abs(x - (b[i] as number)) / Math.abs(b[i] as number)));
}
