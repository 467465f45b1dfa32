import { StepSizeTooSmallError } from '../errors.js';
import { type StepSizer, startingDt, type Tolerance } from './controller.js';
import type { EmbeddedPair } from './pairs.js';

/**
 * Where f(state), the first stage's k, is: not evaluated ('none'), in k[0] ('k0': a rejected
 * attempt or the starting step size evaluated it), or in the last stage's k of the attempt
 * just accepted ('last': an FSAL pair's last stage is the new state's first), which the
 * backend moves to k[0] before it uses it. EngineCore keeps it, so that every change that
 * invalidates f(state) (state, spacing, angle, plan, a fixed step) is one place, not one per
 * backend.
 */
export type FirstStage = 'none' | 'k0' | 'last';

/**
 * What an engine supplies to run an embedded pair (part of EngineBackend): the stages of the
 * installed adaptive plan, the error estimate combination and its reduced norm, and the
 * accept step. The state is kept until accept(), so a rejected attempt is retried from it.
 */
export interface AdaptiveBackend {
  /**
   * One attempt of step size h with the installed adaptive plan (runAttempt): the stages,
   * the proposal in the 'next' buffer, then the RMS error norm of dt * sum e_i k_i over all
   * cells and channels with sc = atol + rtol * max(|y0|, |y1|); infinity when not finite.
   * k[0] = f(state) is evaluated only when `first` is 'none'.
   */
  attempt(h: number, rtol: number, atol: number, first: FirstStage): Promise<number>;
  /** The last attempt's proposal becomes the state (a buffer swap). */
  accept(): void;
  /** k[0] = f(state) (evaluated when `first` is 'none'); copies of the state and k[0], for the starting step size. */
  startingFields(first: FirstStage): Promise<{ readonly state: Float32Array; readonly k1: Float32Array }>;
  /** f(state + h * k[0]), the state left as it is (the starting step size's trial step). */
  fieldAfterEuler(h: number): Promise<Float32Array>;
}

export interface AdaptiveRun {
  /** Steps accepted (n unless it stopped). */
  readonly accepted: number;
  /** Set when a retry would have fallen below dtMin: the state is the last accepted one. */
  readonly failure?: StepSizeTooSmallError;
  /** Where f(state) is now, for the next run. */
  readonly first: FirstStage;
}

/**
 * Attempts steps until `n` are accepted: each attempt's size from the sizer (the controller;
 * the starting step size first if it has none), accepted steps swapped in, rejected ones
 * retried from the kept state with the smaller size the sizer gives.
 */
export async function advanceAdaptive(backend: AdaptiveBackend, sizer: StepSizer, pair: EmbeddedPair, tol: Tolerance, n: number, first: FirstStage): Promise<AdaptiveRun> {
  let accepted = 0;
  let at = first;
  while (accepted < n) {
    let h = sizer.next();
    if (h === undefined) {
      const { state, k1 } = await backend.startingFields(at);
      at = 'k0';
      sizer.start(await startingDt(pair, tol, state, k1, (h0) => backend.fieldAfterEuler(h0)));
      h = sizer.next() as number;
    }
    const err = await backend.attempt(h, tol.rtol, tol.atol, at);
    // A rejected attempt is retried from the same state, whose f is now in k[0].
    at = 'k0';
    let ok: boolean;
    try {
      ok = sizer.decide(h, err).accepted;
    } catch (e) {
      if (e instanceof StepSizeTooSmallError) return { accepted, failure: e, first: at };
      throw e;
    }
    if (ok) {
      backend.accept();
      accepted++;
      at = pair.fsal ? 'last' : 'none';
    }
  }
  return { accepted, first: at };
}
