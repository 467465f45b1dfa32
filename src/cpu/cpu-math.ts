import type { Term } from '../solvers/solver.js';

/**
 * target = base + dt[p] * sum_t coef_t * k[stage_t], element-wise over a C x H x W state
 * (p: the pixel; dt is one H x W map). The sum runs in doubles from 0 in term order and
 * each value is rounded to float32 once, on store: the same bits as the plain loop
 * (combineReference), in a loop per channel plane with one to four terms unrolled.
 */
export function combineInto(target: Float32Array, base: Float32Array, dt: Float32Array, terms: readonly Term[], k: readonly Float32Array[], plane: number): void {
  const ks = terms.map((t) => {
    const arr = k[t.stage];
    if (!arr) throw new RangeError(`no buffer for stage ${t.stage}`);
    if (arr.length !== base.length) throw new RangeError(`stage ${t.stage} holds ${arr.length} values, expected ${base.length}`);
    return arr;
  });
  const n = base.length;
  if (target.length !== n || dt.length !== plane || n % plane !== 0) throw new RangeError('combineInto: buffer sizes do not match');
  const c = terms.map((t) => t.coef);
  switch (ks.length) {
    case 1:
      combine1(target, base, dt, ks[0] as Float32Array, c[0] as number, plane);
      return;
    case 2:
      combine2(target, base, dt, ks as [Float32Array, Float32Array], c as [number, number], plane);
      return;
    case 3:
      combine3(target, base, dt, ks as [Float32Array, Float32Array, Float32Array], c as [number, number, number], plane);
      return;
    case 4:
      combine4(target, base, dt, ks as [Float32Array, Float32Array, Float32Array, Float32Array], c as [number, number, number, number], plane);
      return;
    default:
      combineReference(target, base, dt, terms, k, plane);
  }
}

// In the unrolled loops `0 + c * k` keeps the reference's sum exactly, -0 included
// (0 + -0 is +0), so every tableau gives the same bits through either path. Each channel
// plane is a run of subarrays indexed like dt, which V8 compiles to a steadier loop than
// one flat index with a second index into dt.

function combine1(target: Float32Array, base: Float32Array, dt: Float32Array, k0: Float32Array, c0: number, plane: number): void {
  for (let off = 0; off < base.length; off += plane) {
    const end = off + plane;
    const t = target.subarray(off, end);
    const b = base.subarray(off, end);
    const a0 = k0.subarray(off, end);
    for (let p = 0; p < plane; p++) t[p] = (b[p] as number) + (dt[p] as number) * (0 + c0 * (a0[p] as number));
  }
}

function combine2(target: Float32Array, base: Float32Array, dt: Float32Array, k: readonly [Float32Array, Float32Array], c: readonly [number, number], plane: number): void {
  const [c0, c1] = c;
  for (let off = 0; off < base.length; off += plane) {
    const end = off + plane;
    const t = target.subarray(off, end);
    const b = base.subarray(off, end);
    const a0 = k[0].subarray(off, end);
    const a1 = k[1].subarray(off, end);
    for (let p = 0; p < plane; p++) t[p] = (b[p] as number) + (dt[p] as number) * (0 + c0 * (a0[p] as number) + c1 * (a1[p] as number));
  }
}

function combine3(
  target: Float32Array,
  base: Float32Array,
  dt: Float32Array,
  k: readonly [Float32Array, Float32Array, Float32Array],
  c: readonly [number, number, number],
  plane: number,
): void {
  const [c0, c1, c2] = c;
  for (let off = 0; off < base.length; off += plane) {
    const end = off + plane;
    const t = target.subarray(off, end);
    const b = base.subarray(off, end);
    const a0 = k[0].subarray(off, end);
    const a1 = k[1].subarray(off, end);
    const a2 = k[2].subarray(off, end);
    for (let p = 0; p < plane; p++) t[p] = (b[p] as number) + (dt[p] as number) * (0 + c0 * (a0[p] as number) + c1 * (a1[p] as number) + c2 * (a2[p] as number));
  }
}

function combine4(
  target: Float32Array,
  base: Float32Array,
  dt: Float32Array,
  k: readonly [Float32Array, Float32Array, Float32Array, Float32Array],
  c: readonly [number, number, number, number],
  plane: number,
): void {
  const [c0, c1, c2, c3] = c;
  for (let off = 0; off < base.length; off += plane) {
    const end = off + plane;
    const t = target.subarray(off, end);
    const b = base.subarray(off, end);
    const a0 = k[0].subarray(off, end);
    const a1 = k[1].subarray(off, end);
    const a2 = k[2].subarray(off, end);
    const a3 = k[3].subarray(off, end);
    for (let p = 0; p < plane; p++) {
      t[p] = (b[p] as number) + (dt[p] as number) * (0 + c0 * (a0[p] as number) + c1 * (a1[p] as number) + c2 * (a2[p] as number) + c3 * (a3[p] as number));
    }
  }
}

/** The plain loop: any number of terms (and the definition the unrolled loops are tested against). */
export function combineReference(target: Float32Array, base: Float32Array, dt: Float32Array, terms: readonly Term[], k: readonly Float32Array[], plane: number): void {
  const ks = terms.map((t) => {
    const arr = k[t.stage];
    if (!arr) throw new RangeError(`no buffer for stage ${t.stage}`);
    return arr;
  });
  const coefs = terms.map((t) => t.coef);
  const n = base.length;
  for (let i = 0; i < n; i++) {
    let sum = 0;
    for (let t = 0; t < ks.length; t++) sum += (coefs[t] ?? 0) * (ks[t]?.[i] ?? 0);
    target[i] = (base[i] ?? 0) + (dt[i % plane] ?? 0) * sum;
  }
}

/** 'nonfinite' if any value is NaN or infinite, 'overflow' if any |v| > bound, else null. */
export function findDivergence(state: Float32Array, bound: number): 'nonfinite' | 'overflow' | null {
  let overflow = false;
  for (let i = 0; i < state.length; i++) {
    const v = state[i] as number;
    // v - v is NaN exactly when v is NaN or infinite.
    if (v - v !== 0) return 'nonfinite';
    if (v > bound || v < -bound) overflow = true;
  }
  return overflow ? 'overflow' : null;
}

/**
 * An embedded pair's RMS error norm over all values: sqrt(mean((e / sc)^2)) with the error
 * estimate e = h * sum_t coef_t * k[stage_t] and sc = atol + rtol * max(|y0|, |y1|) (in doubles;
 * infinity when not finite). The GPU engine reduces the same sum in shaders/error-norm.wgsl.
 */
export function errorNorm(terms: readonly Term[], k: readonly Float32Array[], h: number, y0: Float32Array, y1: Float32Array, rtol: number, atol: number): number {
  const ks = terms.map((t) => {
    const arr = k[t.stage];
    if (!arr || arr.length !== y0.length) throw new RangeError(`errorNorm: no buffer of ${y0.length} values for stage ${t.stage}`);
    return arr;
  });
  const c = terms.map((t) => t.coef);
  let acc = 0;
  for (let i = 0; i < y0.length; i++) {
    let sum = 0;
    for (let t = 0; t < ks.length; t++) sum += (c[t] as number) * ((ks[t] as Float32Array)[i] as number);
    const sc = atol + rtol * Math.max(Math.abs(y0[i] as number), Math.abs(y1[i] as number));
    const v = (h * sum) / sc;
    acc += v * v;
  }
  const err = Math.sqrt(acc / y0.length);
  return Number.isFinite(err) ? err : Number.POSITIVE_INFINITY;
}
