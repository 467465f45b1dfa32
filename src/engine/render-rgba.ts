import { EngineConfigError } from '../errors.js';
import type { RenderView } from './engine.js';

/** Checks a view against the channel count; returns the first channel it shows. */
export function viewChannel(view: RenderView, channels: number): number {
  if (view.kind === 'rgb') return 0;
  if (!Number.isInteger(view.channel) || view.channel < 0 || view.channel >= channels) {
    throw new EngineConfigError('view.channel', `must be an integer in [0, ${channels}), got ${view.channel}`);
  }
  return view.channel;
}

function toByte(v: number): number {
  // NaN shows as black, like the GPU path (clamp of NaN is implementation-defined there, 0 is the common result).
  const x = Math.min(1, Math.max(0, v + 0.5));
  return Number.isNaN(x) ? 0 : Math.round(x * 255);
}

/** RGBA8 pixels of a C x H x W state: RGB = s[0:3] + 0.5 or grey s[c] + 0.5, clamped; alpha 255. */
export function stateToRgba(state: Float32Array, channels: number, height: number, width: number, view: RenderView): Uint8ClampedArray<ArrayBuffer> {
  const first = viewChannel(view, channels);
  const plane = width * height;
  const out = new Uint8ClampedArray(plane * 4);
  for (let p = 0; p < plane; p++) {
    for (let i = 0; i < 3; i++) {
      const c = view.kind === 'rgb' ? i : first;
      out[p * 4 + i] = toByte(state[c * plane + p] ?? 0);
    }
    out[p * 4 + 3] = 255;
  }
  return out;
}
