import { describe, expect, it } from 'vitest';
import { planStep, runSteps, type StepBackend } from '../../src/solvers/solver.js';
import { SOLVER_NAMES, TABLEAUX } from '../../src/solvers/tableaux.js';
import { readJson } from './helpers/fixtures.js';

interface RawTableau {
  a: number[][];
  b: number[];
  c: number[];
  order: number;
}

const fixture = readJson('tableaux.json') as { version: number; tableaux: Record<string, RawTableau> };

describe('Butcher tableaux', () => {
  it('cover exactly the solvers of tests/fixtures/tableaux.json', () => {
    expect(fixture.version).toBe(1);
    expect([...SOLVER_NAMES].sort()).toEqual(Object.keys(fixture.tableaux).sort());
  });

  it.each(SOLVER_NAMES.map((n) => [n]))('%s equals the Python tableau exactly', (name) => {
    const t = TABLEAUX[name];
    const ref = fixture.tableaux[name];
    expect(ref).toBeDefined();
    // Exact equality: both sides are the same rationals rounded to float64.
    expect(t.a).toEqual(ref?.a);
    expect(t.b).toEqual(ref?.b);
    expect(t.c).toEqual(ref?.c);
    expect(t.order).toBe(ref?.order);
  });

  it.each(SOLVER_NAMES.map((n) => [n]))('%s is consistent (sum b = 1, c = row sums, a strictly lower)', (name) => {
    const t = TABLEAUX[name];
    expect(t.b.reduce((x, y) => x + y, 0)).toBeCloseTo(1, 14);
    t.a.forEach((row, i) => {
      expect(t.c[i]).toBeCloseTo(
        row.reduce((x, y) => x + y, 0),
        14,
      );
      row.forEach((v, j) => {
        if (j >= i) expect(v).toBe(0);
      });
    });
  });
});

/** Runs the shared executor on the scalar ODE y' = lambda * y. */
function integrate(name: (typeof SOLVER_NAMES)[number], y0: number, lambda: number, dt: number, steps: number): number {
  const plan = planStep(TABLEAUX[name]);
  const k: number[] = [];
  let y = y0;
  let stage = 0;
  let next = 0;
  const backend: StepBackend = {
    field: (op) => {
      k[op.stage] = lambda * (op.input === 'state' ? y : stage);
    },
    combine: (op) => {
      const v = y + dt * op.terms.reduce((s, t) => s + t.coef * (k[t.stage] ?? Number.NaN), 0);
      if (op.target === 'stage') stage = v;
      else next = v;
    },
    endStep: () => {
      y = next;
    },
  };
  const r = runSteps(plan, steps, backend);
  expect(r).toBeUndefined();
  return y;
}

describe('shared step executor', () => {
  it('skips zero coefficients: Euler is one field evaluation and one combination', () => {
    expect(planStep(TABLEAUX.euler).ops.map((o) => o.kind)).toEqual(['field', 'combine']);
    const rk4 = planStep(TABLEAUX.rk4);
    expect(rk4.ops.filter((o) => o.kind === 'field')).toHaveLength(4);
    expect(rk4.combines).toBe(4);
  });

  it("one step of each method matches its Taylor polynomial on y' = y", () => {
    // For linear problems an order-p RK method reproduces exp(h) to its degree-p Taylor polynomial.
    const h = 0.1;
    for (const name of SOLVER_NAMES) {
      const p = TABLEAUX[name].order;
      let taylor = 0;
      let term = 1;
      for (let i = 0; i <= p; i++) {
        taylor += term;
        term *= h / (i + 1);
      }
      expect(integrate(name, 1, 1, h, 1)).toBeCloseTo(taylor, 14);
    }
  });

  it('converges at the order of each method', () => {
    for (const name of SOLVER_NAMES) {
      const err = (n: number): number => Math.abs(integrate(name, 1, -1, 1 / n, n) - Math.exp(-1));
      const observed = Math.log2(err(20) / err(40));
      expect(observed).toBeGreaterThan(TABLEAUX[name].order - 0.2);
    }
  });

  it('awaits asynchronous backends step by step in order', async () => {
    const log: string[] = [];
    const plan = planStep(TABLEAUX.heun);
    await runSteps(plan, 2, {
      field: async (op) => {
        await Promise.resolve();
        log.push(`f${op.stage}`);
      },
      combine: (op) => {
        log.push(`c:${op.target}`);
      },
      endStep: () => log.push('|'),
    });
    expect(log).toEqual(['f0', 'c:stage', 'f1', 'c:next', '|', 'f0', 'c:stage', 'f1', 'c:next', '|']);
  });
});
