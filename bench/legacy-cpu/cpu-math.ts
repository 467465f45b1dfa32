// The legacy CPU engine, as it was before its rewrite (src/cpu/ at commit 49ba14b): onnxruntime-web's
// all-in-one build (its 29.5 MB .wasm, WebGPU backend included), one thread, a new input
// tensor per field evaluation, the result copied into a preallocated k, and the plain
// combination loop. Kept only for the "before" rows of `npm run bench`, which times it
// interleaved with today's engine; nothing else imports it.
import type { Term } from '../../src/solvers/solver.js';

/** target = base + dt[p] * sum_t coef_t * k[stage_t], element-wise over a C x H x W state. */
export function combineInto(target: Float32Array, base: Float32Array, dt: Float32Array, terms: readonly Term[], k: readonly Float32Array[], plane: number): void {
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
    const v = state[i] ?? 0;
    if (!Number.isFinite(v)) return 'nonfinite';
    if (Math.abs(v) > bound) overflow = true;
  }
  return overflow ? 'overflow' : null;
}
