import { describe, expect, it } from 'vitest';
import { DEFAULT_STATE, type DemoState, parseState, roundDt, roundRtol, serializeState } from '../../apps/demo/url-state.js';

// The demo's URL state: a link must reproduce the view, and a hand-edited URL with bad
// values must fall back to the defaults rather than break the page.

describe('demo URL state', () => {
  it('round-trips every control through the query string', () => {
    const s: DemoState = {
      ...DEFAULT_STATE,
      manifest: '/tests/e2e/fixtures/manifest.json',
      model: 'bubbly_0101-euler',
      backend: 'cpu',
      solver: 'heun',
      dt: 0.5,
      spf: 8,
      seed: 4294967295,
      size: 64,
      zoom: 2,
      dx: 1.5,
      dy: 0.25,
      view: 11,
      autoReset: true,
      compare: true,
      solver2: 'ssprk3',
      dt2: 0.1,
      playing: false,
      stop: 300,
    };
    expect(parseState(serializeState(s))).toEqual(s);
  });

  it('writes only what differs from the defaults (plus dt and seed, always shown)', () => {
    expect(serializeState({ ...DEFAULT_STATE })).toBe('?dt=1&seed=0');
    expect(parseState('')).toEqual(DEFAULT_STATE);
  });

  it.each([
    ['dt=0', 'dt'],
    ['dt=2', 'dt'],
    ['dt=abc', 'dt'],
    ['spf=0', 'spf'],
    ['spf=1.5', 'spf'],
    ['seed=-1', 'seed'],
    ['seed=4294967296', 'seed'],
    ['size=100', 'size'],
    ['zoom=5', 'zoom'],
    ['dx=0.1', 'dx'],
    ['dy=9', 'dy'],
    ['backend=gpu', 'backend'],
    ['solver=rk5', 'solver'],
    ['rtol=0', 'rtol'],
    ['rtol=0.5', 'rtol'],
    ['rtol=1e-9', 'rtol'],
    ['stop=-3', 'stop'],
  ] as const)('%s falls back to the default %s', (query, key) => {
    expect(parseState(`?${query}`)[key]).toEqual(DEFAULT_STATE[key]);
  });

  it('view: rgb, a channel, or rgb for nonsense', () => {
    expect(parseState('?view=rgb').view).toBe(-1);
    expect(parseState('?view=3').view).toBe(3);
    expect(parseState('?view=-2').view).toBe(-1);
  });

  it('the second dt defaults to the first', () => {
    expect(parseState('?dt=0.25').dt2).toBe(0.25);
  });

  it('roundDt clamps to [0.01, 1] and keeps three significant digits', () => {
    expect(roundDt(10 ** -0.1)).toBe(0.794);
    expect(roundDt(0.001)).toBe(0.01);
    expect(roundDt(3)).toBe(1);
  });

  it('the adaptive solvers and their rtol round-trip; rtol is left out at its default', () => {
    const s = parseState('?solver=dopri5&compare=1&solver2=bs3&rtol=0.0001');
    expect([s.solver, s.solver2, s.rtol]).toEqual(['dopri5', 'bs3', 1e-4]);
    expect(parseState(serializeState(s))).toEqual(s);
    expect(serializeState(s)).toContain('rtol=0.0001');
    expect(serializeState({ ...s, rtol: DEFAULT_STATE.rtol })).not.toContain('rtol');
  });

  it('roundRtol clamps to [1e-6, 0.1] and keeps two significant digits', () => {
    expect(roundRtol(10 ** -3.5)).toBe(0.00032);
    expect(roundRtol(1)).toBe(0.1);
    expect(roundRtol(1e-9)).toBe(1e-6);
  });
});
