import { EngineConfigError, StepSizeTooSmallError } from '../errors.js';
import type { EmbeddedPair } from './pairs.js';

// The step-size controller of the adaptive solvers, the same as solvers.Controller and
// AdaptiveIntegrator of tools/train_py/nca_lab/solvers.py for one group (the whole grid):
// the same constants (tests/fixtures/adaptive.json, "controller"), the same starting step
// size and the same order of decisions, so the engines reproduce the Python accept/reject
// sequence (tests/ts/adaptive-golden.test.ts). docs/method.md, "Adaptive test solvers".

export const CONTROLLER = Object.freeze({
  safety: 0.9,
  facMin: 0.2,
  facMax: 10,
  /** PI control: 0 is the plain (I) controller. */
  beta: 0,
  rtol: 1e-3,
  atol: 1e-6,
  dtMin: 1e-4,
  dtMax: 10,
});

/** The tolerances and step-size bounds of an adaptive solver; every field optional in setTolerance(). */
export interface Tolerance {
  readonly rtol: number;
  readonly atol: number;
  /** A rejected step may not retry below this (then the run stops: diverged, reason 'stepsize'). */
  readonly dtMin: number;
  /** The largest step. */
  readonly dtMax: number;
  /** The first step tried after a reset or a change of solver; undefined: the starting-step heuristic. */
  readonly firstDt: number | undefined;
}

export const DEFAULT_TOLERANCE: Tolerance = Object.freeze({ rtol: CONTROLLER.rtol, atol: CONTROLLER.atol, dtMin: CONTROLLER.dtMin, dtMax: CONTROLLER.dtMax, firstDt: undefined });

/** Validates a partial tolerance over `base`; EngineConfigError names the offending field. */
export function checkTolerance(change: Partial<Tolerance>, base: Tolerance): Tolerance {
  if (typeof change !== 'object' || change === null) throw new EngineConfigError('tolerance', 'must be an object');
  const positive = (name: keyof Tolerance): number | undefined => {
    const v = change[name];
    if (v === undefined) return undefined;
    if (typeof v !== 'number' || !Number.isFinite(v) || !(v > 0)) throw new EngineConfigError(name, `must be a positive finite number, got ${String(v)}`);
    return v;
  };
  const t: Tolerance = {
    rtol: positive('rtol') ?? base.rtol,
    atol: positive('atol') ?? base.atol,
    dtMin: positive('dtMin') ?? base.dtMin,
    dtMax: positive('dtMax') ?? base.dtMax,
    firstDt: 'firstDt' in change ? positive('firstDt') : base.firstDt,
  };
  if (t.rtol > 1) throw new EngineConfigError('rtol', `must be at most 1, got ${t.rtol}`);
  if (!(t.dtMin < t.dtMax)) throw new EngineConfigError('dtMin', `must be below dtMax, got ${t.dtMin} and ${t.dtMax}`);
  return Object.freeze(t);
}

/** What a controller tells the driver after an attempt. */
export interface Decision {
  readonly accepted: boolean;
}

/** Chooses every attempt's step size from the error norms (the driver, src/solvers/adaptive.ts, runs it). */
export interface StepSizer {
  /** The step size of the next attempt, exactly as the state sees it (float32), or undefined before the first. */
  next(): number | undefined;
  /** Sets the first step size (the driver computed it with startingDt). */
  start(dt: number): void;
  /** Records an attempt of size h with error norm err; throws StepSizeTooSmallError when a retry would fall below dtMin. */
  decide(h: number, err: number): Decision;
}

/** Counts and the accepted step sizes, for the engine's adaptive stats. */
export interface AdaptiveStats {
  readonly solver: string;
  /** Accepted and rejected attempts since the last reset (or change of solver). */
  readonly accepted: number;
  readonly rejected: number;
  /** Time simulated: the sum of the accepted step sizes. */
  readonly time: number;
  /** The last accepted step size; NaN before the first. */
  readonly dt: number;
  /** The median of the last (up to 64) accepted step sizes; NaN before the first. */
  readonly dtMedian: number;
  /** The step size the next attempt will try; NaN before the first. */
  readonly nextDt: number;
}

const RECENT = 64;

/**
 * The standard controller (Hairer, Norsett & Wanner I, II.4; their DOPRI5), one global dt:
 * accepted (err <= 1): h * clip(safety * err^-alpha * err_prev^beta, facMin, facMax), no
 * growth right after a rejection; rejected: retried with h * max(facMin, safety * err^-alpha);
 * then clipped to [dtMin, dtMax]; alpha = 1 / (q + 1) - 0.75 beta with q the lower order.
 */
export class Controller implements StepSizer {
  private dt: number | undefined;
  private errPrev = 1;
  private afterReject = false;
  private acceptedCount = 0;
  private rejectedCount = 0;
  private t = 0;
  private last = Number.NaN;
  private readonly recent: number[] = [];
  private readonly alpha: number;

  constructor(
    private readonly pair: EmbeddedPair,
    private tol: Tolerance,
  ) {
    this.alpha = 1 / (Math.min(pair.order, pair.embeddedOrder) + 1) - 0.75 * CONTROLLER.beta;
    if (tol.firstDt !== undefined) this.start(tol.firstDt);
  }

  /**
   * New tolerances for the attempts to come: the step size and history are kept, except that
   * before the first attempt the first step size is the new tolerance's firstDt (or the heuristic's).
   */
  setTolerance(tol: Tolerance): void {
    this.tol = tol;
    if (this.acceptedCount + this.rejectedCount === 0) {
      this.dt = undefined;
      if (tol.firstDt !== undefined) this.start(tol.firstDt);
    } else if (this.dt !== undefined) this.dt = Math.min(Math.max(this.dt, tol.dtMin), tol.dtMax);
  }

  get tolerance(): Tolerance {
    return this.tol;
  }

  next(): number | undefined {
    return this.dt === undefined ? undefined : Math.fround(this.dt);
  }

  /** A starting step size that is not a number (a non-finite state) becomes dtMin, so the first attempt fails fast. */
  start(dt: number): void {
    this.dt = Number.isNaN(dt) ? this.tol.dtMin : Math.min(Math.max(dt, this.tol.dtMin), this.tol.dtMax);
  }

  decide(h: number, errIn: number): Decision {
    const err = Number.isFinite(errIn) ? errIn : Number.POSITIVE_INFINITY;
    const { safety, facMin, facMax, beta } = CONTROLLER;
    const { dtMin, dtMax } = this.tol;
    const ok = err <= 1;
    if (ok) {
      const fac = safety * Math.max(err, 1e-10) ** -this.alpha * this.errPrev ** beta;
      const grown = h * Math.min(Math.max(fac, facMin), this.afterReject ? 1 : facMax);
      this.dt = Math.min(Math.max(grown, dtMin), dtMax);
      this.errPrev = Math.max(err, 1e-4);
      this.afterReject = false;
      this.acceptedCount++;
      this.t += h;
      this.last = h;
      this.recent.push(h);
      if (this.recent.length > RECENT) this.recent.shift();
      return { accepted: true };
    }
    const retry = h * Math.max(safety * err ** -this.alpha, facMin);
    // `!(>=)`: a NaN step size fails too, rather than retrying forever.
    if (!(retry >= dtMin)) {
      throw new StepSizeTooSmallError(this.pair.name, this.t, err, h, this.tol.rtol, this.tol.atol, dtMin);
    }
    this.dt = Math.min(retry, dtMax);
    this.afterReject = true;
    this.rejectedCount++;
    return { accepted: false };
  }

  stats(): AdaptiveStats {
    const sorted = [...this.recent].sort((a, b) => a - b);
    const mid = sorted.length / 2;
    const median = sorted.length === 0 ? Number.NaN : sorted.length % 2 ? (sorted[Math.floor(mid)] as number) : ((sorted[mid - 1] as number) + (sorted[mid] as number)) / 2;
    return {
      solver: this.pair.name,
      accepted: this.acceptedCount,
      rejected: this.rejectedCount,
      time: this.t,
      dt: this.last,
      dtMedian: median,
      nextDt: this.next() ?? Number.NaN,
    };
  }
}

/** RMS of v / sc over all values, sc = atol + rtol * |y0| (the starting-step norms). */
function rms(v: (i: number) => number, y0: Float32Array, tol: Tolerance): number {
  let acc = 0;
  for (let i = 0; i < y0.length; i++) {
    const sc = tol.atol + tol.rtol * Math.abs(y0[i] as number);
    const x = v(i) / sc;
    acc += x * x;
  }
  return Math.sqrt(acc / y0.length);
}

/**
 * The starting step size (Hairer, Norsett & Wanner I, II.4; scipy's select_initial_step), as
 * solvers.initial_dt: from y0, f0 = f(y0) and, for the trial step h0, f1 = f(y0 + h0 f0).
 */
export async function startingDt(pair: EmbeddedPair, tol: Tolerance, y0: Float32Array, f0: Float32Array, fieldAfterEuler: (h0: number) => Promise<Float32Array>): Promise<number> {
  const d0 = rms((i) => y0[i] as number, y0, tol);
  const d1 = rms((i) => f0[i] as number, y0, tol);
  const h0 = Math.fround(Math.min(d0 < 1e-5 || d1 < 1e-5 ? 1e-6 : (0.01 * d0) / Math.max(d1, 1e-300), tol.dtMax));
  const f1 = await fieldAfterEuler(h0);
  const d2 = rms((i) => (f1[i] as number) - (f0[i] as number), y0, tol) / h0;
  const dm = Math.max(d1, d2);
  const h1 = dm <= 1e-15 ? Math.max(h0 * 1e-3, 1e-6) : (0.01 / Math.max(dm, 1e-300)) ** (1 / (pair.order + 1));
  return Math.min(Math.max(Math.min(100 * h0, h1), tol.dtMin), tol.dtMax);
}
