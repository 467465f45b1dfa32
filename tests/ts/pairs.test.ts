import { describe, expect, it } from 'vitest';
import { EngineConfigError, StepSizeTooSmallError } from '../../src/errors.js';
import { CONTROLLER, Controller, checkTolerance, DEFAULT_TOLERANCE } from '../../src/solvers/controller.js';
import { ENGINE_SOLVERS, isEngineSolver, isPairName, PAIR_NAMES, PAIRS } from '../../src/solvers/pairs.js';
import { planPair, runAttempt } from '../../src/solvers/solver.js';
import { SOLVER_NAMES } from '../../src/solvers/tableaux.js';
import { readJson } from './helpers/fixtures.js';

interface RawPair {
  a: number[][];
  b: number[];
  b_hat: number[];
  c: number[];
  e: number[];
  order: number;
  embedded_order: number;
  fsal: boolean;
}

const fixture = readJson('adaptive.json') as {
  version: number;
  pairs: Record<string, RawPair>;
  controller: { norm: string; safety: number; fac_min: number; fac_max: number; beta: number; rtol: number; atol: number; dt_min: number; dt_max: number };
};

describe('embedded pairs (src/solvers/pairs.ts) against tests/fixtures/adaptive.json', () => {
  it('cover exactly the pairs of the fixture, after the fixed-step solvers', () => {
    expect(fixture.version).toBe(1);
    expect([...PAIR_NAMES].sort()).toEqual(Object.keys(fixture.pairs).sort());
    expect(ENGINE_SOLVERS).toEqual([...SOLVER_NAMES, ...PAIR_NAMES]);
    expect(isPairName('dopri5') && isEngineSolver('bs3') && isEngineSolver('rk4')).toBe(true);
    expect(isPairName('rk4') || isEngineSolver('rk45')).toBe(false);
  });

  it.each(PAIR_NAMES.map((n) => [n]))('%s equals the Python pair exactly', (name) => {
    const p = PAIRS[name];
    const ref = fixture.pairs[name];
    expect(ref).toBeDefined();
    // Exact equality: both sides are the same rationals rounded to float64.
    expect(p.tableau.a).toEqual(ref?.a);
    expect(p.tableau.b).toEqual(ref?.b);
    expect(p.bHat).toEqual(ref?.b_hat);
    expect(p.tableau.c).toEqual(ref?.c);
    expect(p.e).toEqual(ref?.e);
    expect(p.order).toBe(ref?.order);
    expect(p.tableau.order).toBe(ref?.order);
    expect(p.embeddedOrder).toBe(ref?.embedded_order);
    expect(p.fsal).toBe(ref?.fsal);
  });

  it('the controller constants equal the Python controller defaults', () => {
    const c = fixture.controller;
    expect(c.norm).toBe('rms');
    expect(CONTROLLER).toEqual({ safety: c.safety, facMin: c.fac_min, facMax: c.fac_max, beta: c.beta, rtol: c.rtol, atol: c.atol, dtMin: c.dt_min, dtMax: c.dt_max });
  });
});

describe('adaptive step plan', () => {
  it('an FSAL pair writes its last stage input to next, evaluates the field there and has no final combination', () => {
    const plan = planPair(PAIRS.dopri5);
    const last = plan.ops.at(-1);
    expect(last).toEqual({ kind: 'field', input: 'next', stage: 6 });
    expect(plan.ops.at(-2)).toMatchObject({ kind: 'combine', target: 'next' });
    expect(plan.ops.filter((o) => o.kind === 'field')).toHaveLength(7);
    expect(plan.adaptive?.error.map((t) => t.stage)).toEqual([0, 2, 3, 4, 5, 6]);
    expect(plan.adaptive?.fsal).toBe(true);
  });

  it('runAttempt from op 1 skips the first field evaluation (k[0] known)', () => {
    const plan = planPair(PAIRS.bs3);
    const seen: number[] = [];
    const backend = { field: (_op: unknown, i: number) => void seen.push(i), combine: (_op: unknown, i: number) => void seen.push(i) };
    runAttempt(plan, backend, 1);
    expect(seen).toEqual(plan.ops.map((_, i) => i).slice(1));
  });
});

describe('step-size controller', () => {
  it('accepts, grows by at most facMax, does not grow right after a rejection and refuses to go below dtMin', () => {
    const ctl = new Controller(PAIRS.bs3, checkTolerance({ firstDt: 1 }, DEFAULT_TOLERANCE));
    expect(ctl.next()).toBe(1);
    expect(ctl.decide(1, 0).accepted).toBe(true);
    expect(ctl.next()).toBe(10);
    expect(ctl.decide(10, 8).accepted).toBe(false);
    // alpha = 1/3 for bs3: 10 * 0.9 * 8^(-1/3) = 4.5.
    expect(ctl.next()).toBeCloseTo(4.5, 6);
    expect(ctl.decide(4.5, 1e-6).accepted).toBe(true);
    expect(ctl.next()).toBeCloseTo(4.5, 6);
    expect(ctl.stats()).toMatchObject({ accepted: 2, rejected: 1, time: 5.5, dt: 4.5 });
    expect(ctl.decide(4.5, Number.NaN).accepted).toBe(false);
    expect(ctl.next()).toBeCloseTo(0.9, 6);
    const tiny = new Controller(PAIRS.dopri5, checkTolerance({ firstDt: 2e-4 }, DEFAULT_TOLERANCE));
    expect(() => tiny.decide(2e-4, 1e6)).toThrow(StepSizeTooSmallError);
  });

  it('tolerances are validated field by field', () => {
    for (const bad of [{ rtol: 0 }, { rtol: -1 }, { rtol: 2 }, { atol: Number.NaN }, { dtMin: 20 }, { dtMax: Number.POSITIVE_INFINITY }, { firstDt: 0 }]) {
      expect(() => checkTolerance(bad, DEFAULT_TOLERANCE)).toThrow(EngineConfigError);
    }
    expect(checkTolerance({ rtol: 1e-5 }, DEFAULT_TOLERANCE)).toMatchObject({ rtol: 1e-5, atol: 1e-6, dtMin: 1e-4, dtMax: 10 });
  });
});
