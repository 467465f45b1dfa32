import { describe, expect, it } from 'vitest';
import { parseAttributes } from '../../apps/widget/attributes.js';

// <noise-nca> attribute validation: every bad value gets one message naming the attribute,
// its value and what is allowed; good values give the configuration.

const parse = (attrs: Record<string, string>) => parseAttributes((name) => attrs[name] ?? null);

describe('<noise-nca> attributes', () => {
  it('defaults: only src is required', () => {
    expect(parse({ src: 'm/model.json' })).toEqual({
      ok: true,
      config: { src: 'm/model.json', solver: undefined, dt: undefined, seed: 0, size: 128, backend: 'auto', stepsPerFrame: 1, maxSteps: undefined, paused: false },
    });
  });

  it('reads every attribute', () => {
    const r = parse({ src: 'a.json', solver: 'rk4', dt: '0.5', seed: '7', size: '64', backend: 'cpu', 'steps-per-frame': '4', 'max-steps': '32', paused: '' });
    expect(r).toEqual({ ok: true, config: { src: 'a.json', solver: 'rk4', dt: 0.5, seed: 7, size: 64, backend: 'cpu', stepsPerFrame: 4, maxSteps: 32, paused: true } });
  });

  it.each([
    [{}, 'src is required: the URL of a model.json (docs/model-format.md)'],
    [{ src: '  ' }, 'src is required: the URL of a model.json (docs/model-format.md)'],
    [{ src: 'a', solver: 'rk5' }, 'solver="rk5" is not a solver; expected one of euler, heun, midpoint, ralston, ssprk3, rk4'],
    [{ src: 'a', dt: 'fast' }, 'dt="fast" must be a number in [0.001, 2]'],
    [{ src: 'a', dt: '0' }, 'dt="0" must be a number in [0.001, 2]'],
    [{ src: 'a', seed: '-1' }, 'seed="-1" must be an integer in [0, 4294967295]'],
    [{ src: 'a', seed: '1.5' }, 'seed="1.5" must be an integer in [0, 4294967295]'],
    [{ src: 'a', size: '4096' }, 'size="4096" must be an integer in [8, 512]'],
    [{ src: 'a', size: '' }, 'size="" must be an integer in [8, 512]'],
    [{ src: 'a', 'steps-per-frame': '0' }, 'steps-per-frame="0" must be an integer in [1, 64]'],
    [{ src: 'a', 'max-steps': 'x' }, 'max-steps="x" must be an integer in [0, 1000000]'],
    [{ src: 'a', backend: 'gpu' }, 'backend="gpu" must be one of auto, webgpu, cpu'],
  ] as const)('%j: %s', (attrs, message) => {
    expect(parse(attrs)).toEqual({ ok: false, errors: [message] });
  });

  it('reports every bad attribute at once', () => {
    const r = parse({ dt: 'x', size: '1' });
    expect(r.ok).toBe(false);
    if (!r.ok) expect(r.errors).toHaveLength(3);
  });
});
