import { describe, expect, it } from 'vitest';
import { stateToRgba } from '../../src/engine/render-rgba.js';
import { EngineConfigError } from '../../src/errors.js';

describe("state to RGBA (the CPU engine's render)", () => {
  // 4 channels, 1 x 2 cells: channel-major C x H x W.
  const state = new Float32Array([
    -0.5,
    0.7, // c0
    0.0,
    -2.0, // c1
    0.25,
    Number.NaN, // c2
    0.1,
    0.2, // c3
  ]);

  it('RGB = s[0:3] + 0.5, clamped, NaN black, alpha opaque', () => {
    expect([...stateToRgba(state, 4, 1, 2, { kind: 'rgb' })]).toEqual([0, 128, 191, 255, 255, 0, 0, 255]);
  });

  it('a hidden channel as grey', () => {
    expect([...stateToRgba(state, 4, 1, 2, { kind: 'channel', channel: 3 })]).toEqual([153, 153, 153, 255, 179, 179, 179, 255]);
  });

  it('refuses a channel the model does not have', () => {
    expect(() => stateToRgba(state, 4, 1, 2, { kind: 'channel', channel: 4 })).toThrow(EngineConfigError);
  });
});
