import { combineInto } from '../../../src/cpu/cpu-math.js';
import { seededState } from '../../../src/engine/noise.js';
import { encodeFloat32 } from '../../../src/model/base64.js';
import { LAPLACIAN_SPLITS, type NcaModel, parseModel } from '../../../src/model/model.js';
import { planStep, runSteps } from '../../../src/solvers/solver.js';
import { type SolverName, TABLEAUX } from '../../../src/solvers/tableaux.js';

// A plain-loop reference of docs/model-format.md "The field", straight from the
// formulas, for model shapes the golden fixture does not cover (channels not a
// multiple of 4, other hidden sizes) and for per-pixel dt maps.

export const SOBEL_X = [-1, 0, 1, -2, 0, 2, -1, 0, 1];
export const SOBEL_Y = [-1, -2, -1, 0, 0, 0, 1, 2, 1];
export const transpose3 = (k: readonly number[]): number[] => [0, 3, 6, 1, 4, 7, 2, 5, 8].map((i) => k[i] ?? 0);

/** f(s); `angle` is the per-cell perception angle in radians (absent: 0, the plain gradient). */
export function referenceField(m: NcaModel, s: Float32Array, H: number, W: number, invDx: Float32Array, invDy: Float32Array, angle?: Float32Array): Float32Array {
  const C = m.channels;
  const plane = H * W;
  const out = new Float32Array(C * plane);
  const perc = new Float64Array(4 * C);
  const lapX = LAPLACIAN_SPLITS[m.laplacianSplit];
  const lapY = transpose3(lapX);
  for (let y = 0; y < H; y++) {
    for (let x = 0; x < W; x++) {
      const p = y * W + x;
      for (let c = 0; c < C; c++) {
        let sx = 0;
        let sy = 0;
        let lx = 0;
        let ly = 0;
        for (let r = 0; r < 3; r++) {
          for (let q = 0; q < 3; q++) {
            const v = s[c * plane + ((y + r - 1 + H) % H) * W + ((x + q - 1 + W) % W)] ?? 0;
            const i = r * 3 + q;
            sx += (SOBEL_X[i] ?? 0) * v;
            sy += (SOBEL_Y[i] ?? 0) * v;
            lx += (lapX[i] ?? 0) * v;
            ly += (lapY[i] ?? 0) * v;
          }
        }
        const ix = invDx[p] ?? 1;
        const iy = invDy[p] ?? 1;
        // docs/method.md: the gradient (sobel_x / dx, sobel_y / dy) read in the frame turned by theta.
        const theta = angle?.[p] ?? 0;
        const [cos, sin] = [Math.cos(theta), Math.sin(theta)];
        perc[4 * c] = s[c * plane + p] ?? 0;
        perc[4 * c + 1] = cos * sx * ix - sin * sy * iy;
        perc[4 * c + 2] = sin * sx * ix + cos * sy * iy;
        perc[4 * c + 3] = lx * ix * ix + ly * iy * iy;
      }
      for (let j = 0; j < m.hidden; j++) {
        let h = m.b1[j] ?? 0;
        for (let f = 0; f < 4 * C; f++) h += (m.w1[j * 4 * C + f] ?? 0) * (perc[f] ?? 0);
        if (h <= 0) continue;
        for (let c = 0; c < C; c++) out[c * plane + p] = (out[c * plane + p] ?? 0) + (m.w2[c * m.hidden + j] ?? 0) * h;
      }
    }
  }
  return out;
}

/** `steps` steps of `solver` with the reference field, through the shared executor. */
export function referenceRun(
  m: NcaModel,
  seed: number,
  H: number,
  W: number,
  solver: SolverName,
  dt: Float32Array,
  invDx: Float32Array,
  invDy: Float32Array,
  steps: number,
  angle?: Float32Array,
): Float32Array {
  const plan = planStep(TABLEAUX[solver]);
  const plane = H * W;
  let state: Float32Array = seededState(seed, m.channels, H, W, m.noiseLevel);
  let next: Float32Array = new Float32Array(state.length);
  const stage = new Float32Array(state.length);
  const k: Float32Array[] = [];
  void runSteps(plan, steps, {
    field: (op) => {
      k[op.stage] = referenceField(m, op.input === 'state' ? state : stage, H, W, invDx, invDy, angle);
    },
    combine: (op) => combineInto(op.target === 'stage' ? stage : next, state, dt, op.terms, k, plane),
    endStep: () => {
      [state, next] = [next, state];
    },
  });
  return state;
}

/** A valid random model (deterministic LCG) of any shape, through the real loader. */
export function randomModel(channels: number, hidden: number, scale = 0.3): NcaModel {
  let x = 12345;
  const rand = (): number => {
    x = (Math.imul(x, 1103515245) + 12345) >>> 0;
    return (x / 2 ** 32 - 0.5) * 2 * scale;
  };
  const fill = (n: number): string => encodeFloat32(Float32Array.from({ length: n }, rand));
  return parseModel({
    format: 'noise-nca',
    version: 1,
    name: `random-${channels}-${hidden}`,
    channels,
    hidden,
    filters: ['identity', 'sobel_x', 'sobel_y', 'laplacian'],
    noise_level: 1,
    weights: {
      encoding: 'base64-float32-le',
      w1: { shape: [hidden, 4 * channels], data: fill(hidden * 4 * channels) },
      b1: { shape: [hidden], data: fill(hidden) },
      w2: { shape: [channels, hidden], data: fill(channels * hidden) },
    },
  });
}
