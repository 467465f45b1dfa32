import type { ScalarOrMap } from '../engine/params.js';
import type { NcaModel } from '../model/model.js';
import { channelQuads } from './shader-source.js';

// Conversions between the model's row-major tensors / C x H x W states and the
// vec4-per-channel-quad layouts the kernels read (see shaders/field.wgsl.tmpl).

/** w1[(j * C4 + q) * 4 + f] component i = W1[j, 4 * (4q + i) + f]. */
export function packW1(model: NcaModel): Float32Array {
  const { channels: C, hidden } = model;
  const c4 = channelQuads(C);
  const out = new Float32Array(hidden * c4 * 16);
  for (let j = 0; j < hidden; j++) {
    for (let c = 0; c < C; c++) {
      const q = c >> 2;
      const i = c & 3;
      for (let f = 0; f < 4; f++) out[((j * c4 + q) * 4 + f) * 4 + i] = model.w1[j * 4 * C + 4 * c + f] ?? 0;
    }
  }
  return out;
}

/** w2t[j * C4 + q] component i = W2[4q + i, j]. */
export function packW2t(model: NcaModel): Float32Array {
  const { channels: C, hidden } = model;
  const c4 = channelQuads(C);
  const out = new Float32Array(hidden * c4 * 4);
  for (let j = 0; j < hidden; j++) {
    for (let c = 0; c < C; c++) out[(j * c4 + (c >> 2)) * 4 + (c & 3)] = model.w2[c * hidden + j] ?? 0;
  }
  return out;
}

/** C x H x W -> cell-major vec4 quads (padding channels zero). */
export function packState(chw: Float32Array, channels: number, plane: number): Float32Array {
  const c4 = channelQuads(channels);
  const out = new Float32Array(plane * c4 * 4);
  for (let c = 0; c < channels; c++) {
    for (let p = 0; p < plane; p++) out[p * c4 * 4 + c] = chw[c * plane + p] ?? 0;
  }
  return out;
}

/** Cell-major vec4 quads -> C x H x W. */
export function unpackState(packed: Float32Array, channels: number, plane: number): Float32Array {
  const c4 = channelQuads(channels);
  const out = new Float32Array(channels * plane);
  for (let c = 0; c < channels; c++) {
    for (let p = 0; p < plane; p++) out[c * plane + p] = packed[p * c4 * 4 + c] ?? 0;
  }
  return out;
}

/** One value of a scalar or H x W map at cell i. */
const at = (v: ScalarOrMap, i: number): number => (typeof v === 'number' ? v : (v[i] ?? Number.NaN));

/**
 * The field kernel's per-cell perception frame, a vec4 per cell: (1 / dx, 1 / dy, cos θ, sin θ),
 * computed in float64 and stored as float32. θ is read as the float32 the CPU engine's angle
 * tensor holds (a scalar is rounded to float32 first), so both engines turn by the same angle.
 * θ = 0 gives (.., .., 1, 0) exactly, which the kernel turns into the unrotated gradient bit for bit.
 * Inputs are validated (positive spacings, finite angles).
 */
export function packFrame(cells: number, dx: ScalarOrMap, dy: ScalarOrMap, angle: ScalarOrMap): Float32Array {
  const out = new Float32Array(cells * 4);
  for (let i = 0; i < cells; i++) {
    const theta = Math.fround(at(angle, i));
    out[4 * i] = 1 / at(dx, i);
    out[4 * i + 1] = 1 / at(dy, i);
    out[4 * i + 2] = Math.cos(theta);
    out[4 * i + 3] = Math.sin(theta);
  }
  return out;
}
