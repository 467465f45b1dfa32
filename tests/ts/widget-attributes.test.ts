import { describe, expect, it } from 'vitest';
import { type AttributeProblem, parseAttributes } from '../../apps/widget/attributes.js';
import { ReportedProblems } from '../../apps/widget/reported.js';

// <noise-nca> attribute validation: every bad value gets one message naming the attribute,
// its value and what is allowed; good values give the configuration. And the element's
// record of what it reported: each bad attribute once per value.

const parse = (attrs: Record<string, string>) => parseAttributes((name) => attrs[name] ?? null);

describe('<noise-nca> attributes', () => {
  it('defaults: only src is required', () => {
    expect(parse({ src: 'm/model.json' })).toEqual({
      ok: true,
      config: {
        src: 'm/model.json',
        solver: undefined,
        dt: undefined,
        rtol: undefined,
        seed: 0,
        size: 128,
        backend: 'auto',
        stepsPerFrame: 1,
        maxSteps: undefined,
        paused: false,
        rotation: 0,
        alignment: 'cartesian',
        fetchTimeout: 30,
        blendSrc: undefined,
        blendAmount: 0.5,
      },
    });
  });

  it('the adaptive solvers and rtol', () => {
    const r = parse({ src: 'a.json', solver: 'dopri5', rtol: '1e-4' });
    expect(r.ok && r.config.solver).toBe('dopri5');
    expect(r.ok && r.config.rtol).toBe(1e-4);
    expect(parse({ src: 'a.json', solver: 'bs3' }).ok).toBe(true);
  });

  it('reads every attribute', () => {
    const r = parse({
      src: 'a.json',
      solver: 'rk4',
      dt: '0.5',
      seed: '7',
      size: '64',
      backend: 'cpu',
      'steps-per-frame': '4',
      'max-steps': '32',
      paused: '',
      rotation: '-22.5',
      alignment: 'bipolar',
      'fetch-timeout': '5',
      'blend-src': ' b/model.json ',
      'blend-amount': '0.25',
    });
    expect(r).toEqual({
      ok: true,
      config: {
        src: 'a.json',
        solver: 'rk4',
        dt: 0.5,
        rtol: undefined,
        seed: 7,
        size: 64,
        backend: 'cpu',
        stepsPerFrame: 4,
        maxSteps: 32,
        paused: true,
        rotation: -22.5,
        alignment: 'bipolar',
        fetchTimeout: 5,
        blendSrc: 'b/model.json',
        blendAmount: 0.25,
      },
    });
  });

  it.each([
    [{}, 'src', null, 'src is required: the URL of a model.json (docs/model-format.md)'],
    [{ src: '  ' }, 'src', '  ', 'src is required: the URL of a model.json (docs/model-format.md)'],
    [{ src: 'a', solver: 'rk5' }, 'solver', 'rk5', 'solver="rk5" is not a solver; expected one of euler, heun, midpoint, ralston, ssprk3, rk4, bs3, dopri5'],
    [{ src: 'a', rtol: '0' }, 'rtol', '0', 'rtol="0" must be a number in [1e-8, 0.5]'],
    [{ src: 'a', rtol: 'tight' }, 'rtol', 'tight', 'rtol="tight" must be a number in [1e-8, 0.5]'],
    [{ src: 'a', dt: 'fast' }, 'dt', 'fast', 'dt="fast" must be a number in [0.001, 2]'],
    [{ src: 'a', dt: '0' }, 'dt', '0', 'dt="0" must be a number in [0.001, 2]'],
    [{ src: 'a', seed: '-1' }, 'seed', '-1', 'seed="-1" must be an integer in [0, 4294967295]'],
    [{ src: 'a', seed: '1.5' }, 'seed', '1.5', 'seed="1.5" must be an integer in [0, 4294967295]'],
    [{ src: 'a', size: '4096' }, 'size', '4096', 'size="4096" must be an integer in [8, 512]'],
    [{ src: 'a', size: '' }, 'size', '', 'size="" must be an integer in [8, 512]'],
    [{ src: 'a', 'steps-per-frame': '0' }, 'steps-per-frame', '0', 'steps-per-frame="0" must be an integer in [1, 64]'],
    [{ src: 'a', 'max-steps': 'x' }, 'max-steps', 'x', 'max-steps="x" must be an integer in [0, 1000000]'],
    [{ src: 'a', backend: 'gpu' }, 'backend', 'gpu', 'backend="gpu" must be one of auto, webgpu, cpu'],
    [{ src: 'a', rotation: 'abc' }, 'rotation', 'abc', 'rotation="abc" must be a number of degrees in [-360000, 360000]'],
    [{ src: 'a', rotation: '' }, 'rotation', '', 'rotation="" must be a number of degrees in [-360000, 360000]'],
    [{ src: 'a', rotation: 'Infinity' }, 'rotation', 'Infinity', 'rotation="Infinity" must be a number of degrees in [-360000, 360000]'],
    [{ src: 'a', rotation: '-360001' }, 'rotation', '-360001', 'rotation="-360001" must be a number of degrees in [-360000, 360000]'],
    [{ src: 'a', alignment: 'spiral' }, 'alignment', 'spiral', 'alignment="spiral" must be one of cartesian, polar, bipolar'],
    [{ src: 'a', alignment: 'POLAR' }, 'alignment', 'POLAR', 'alignment="POLAR" must be one of cartesian, polar, bipolar'],
    [{ src: 'a', 'fetch-timeout': '0' }, 'fetch-timeout', '0', 'fetch-timeout="0" must be an integer in [1, 600]'],
    [{ src: 'a', 'blend-amount': '1.5' }, 'blend-amount', '1.5', 'blend-amount="1.5" must be a number in [0, 1]'],
    [{ src: 'a', 'blend-amount': 'half' }, 'blend-amount', 'half', 'blend-amount="half" must be a number in [0, 1]'],
    [{ src: 'a', 'blend-amount': '' }, 'blend-amount', '', 'blend-amount="" must be a number in [0, 1]'],
  ] as const)('%j: %s', (attrs, attribute, value, message) => {
    expect(parse(attrs)).toEqual({ ok: false, errors: [{ attribute, value, message }] });
  });

  it('rotation: any finite number of degrees up to MAX_ROTATION_DEGREES, either sign', () => {
    for (const [raw, v] of [
      ['90', 90],
      [' -180 ', -180],
      ['720', 720],
      ['360000', 360000],
      ['-360000', -360000],
      ['1e-3', 0.001],
    ] as const) {
      const r = parse({ src: 'a', rotation: raw });
      expect(r.ok && r.config.rotation, raw).toBe(v);
    }
  });

  it('reports every bad attribute at once, one problem per attribute', () => {
    const r = parse({ dt: 'x', size: '1' });
    expect(r.ok).toBe(false);
    if (!r.ok) expect(r.errors.map((e) => e.attribute)).toEqual(['src', 'dt', 'size']);
  });
});

describe('<noise-nca> reported problems', () => {
  const problems = (attrs: Record<string, string>): readonly AttributeProblem[] => {
    const r = parse({ src: 'm.json', ...attrs });
    return r.ok ? [] : r.errors;
  };
  const names = (list: readonly AttributeProblem[]): string[] => list.map((p) => p.attribute);

  it('static HTML: seven validation passes over six bad attributes report each attribute once', () => {
    const bad = { solver: 'rk5', dt: 'fast', seed: '-1', size: '4096', backend: 'metal', 'steps-per-frame': '0' };
    const log = new ReportedProblems();
    // One pass per attributeChangedCallback of the upgrade, one for connectedCallback.
    const reported = Array.from({ length: 7 }, () => log.fresh(problems(bad))).flat();
    expect(names(reported)).toEqual(['solver', 'dt', 'seed', 'size', 'steps-per-frame', 'backend']);
  });

  it('reports an attribute again once its value changed, or after it was fine in between', () => {
    const log = new ReportedProblems();
    expect(names(log.fresh(problems({ dt: 'fast', seed: '-1' })))).toEqual(['dt', 'seed']);
    // Another bad dt: reported; the unchanged seed is not.
    expect(names(log.fresh(problems({ dt: 'slow', seed: '-1' })))).toEqual(['dt']);
    // seed fixed, then broken the same way again: a new report.
    expect(names(log.fresh(problems({ dt: 'slow' })))).toEqual([]);
    expect(names(log.fresh(problems({ dt: 'slow', seed: '-1' })))).toEqual(['seed']);
    // All fine (a successful build), then the old problem again.
    expect(log.fresh([])).toEqual([]);
    expect(names(log.fresh(problems({ dt: 'slow' })))).toEqual(['dt']);
  });
});
