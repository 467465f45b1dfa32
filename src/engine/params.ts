import { EngineConfigError } from '../errors.js';

/** A scalar, or a per-pixel map of H x W values (row-major, y down). */
export type ScalarOrMap = number | Float32Array;

/** Largest grid side an engine accepts (the GPU engine may refuse less, per device limits). */
export const MAX_GRID_SIDE = 4096;

export function checkGrid(width: number, height: number): void {
  for (const [name, v] of [
    ['width', width],
    ['height', height],
  ] as const) {
    if (!Number.isInteger(v) || v < 1 || v > MAX_GRID_SIDE) {
      throw new EngineConfigError(name, `must be an integer in [1, ${MAX_GRID_SIDE}], got ${v}`);
    }
  }
}

export function checkSeed(seed: number): number {
  if (!Number.isInteger(seed) || seed < 0 || seed >= 2 ** 32) {
    throw new EngineConfigError('seed', `must be an integer in [0, 2^32), got ${seed}`);
  }
  return seed;
}

/** Expands a positive scalar or map to a full H x W map, applying `transform` (e.g. 1/x). */
export function expandPositive(v: ScalarOrMap, option: string, width: number, height: number, transform: (x: number) => number = (x) => x): Float32Array {
  const n = width * height;
  const out = new Float32Array(n);
  if (typeof v === 'number') {
    checkPositive(v, option);
    out.fill(transform(v));
    return out;
  }
  if (v.length !== n) throw new EngineConfigError(option, `map has ${v.length} values, expected width * height = ${n}`);
  for (let i = 0; i < n; i++) {
    const x = v[i] ?? Number.NaN;
    checkPositive(x, `${option}[${i}]`);
    out[i] = transform(x);
  }
  return out;
}

/**
 * A finite scalar or an H x W map of finite values (any sign: the perception angle), as a copy
 * the caller cannot change behind the engine's back.
 */
export function checkFinite(v: ScalarOrMap, option: string, width: number, height: number): ScalarOrMap {
  return checkEach(v, option, width, height, Number.isFinite, { number: 'a finite number', value: 'finite' });
}

/**
 * A blend amount: a scalar or an H x W map of values in [0, 1] (the share of the partner model's
 * field in each cell), as a copy the caller cannot change behind the engine's back.
 */
export function checkUnitInterval(v: ScalarOrMap, option: string, width: number, height: number): ScalarOrMap {
  return checkEach(v, option, width, height, (x) => x >= 0 && x <= 1, { number: 'a number in [0, 1]', value: 'in [0, 1]' });
}

/** A scalar or an H x W map whose every value passes `ok` (a map returned as a copy); the error names the rule as `rule` words it. */
function checkEach(v: ScalarOrMap, option: string, width: number, height: number, ok: (x: number) => boolean, rule: { number: string; value: string }): ScalarOrMap {
  if (typeof v === 'number') {
    if (!ok(v)) throw new EngineConfigError(option, `must be ${rule.number}, got ${v}`);
    return v;
  }
  const n = width * height;
  if (!(v instanceof Float32Array)) throw new EngineConfigError(option, 'must be a number or a Float32Array of width * height values');
  if (v.length !== n) throw new EngineConfigError(option, `map has ${v.length} values, expected width * height = ${n}`);
  for (let i = 0; i < n; i++) {
    const x = v[i] ?? Number.NaN;
    if (!ok(x)) throw new EngineConfigError(option, `map value ${i} must be ${rule.value}, got ${x}`);
  }
  return v.slice();
}

function checkPositive(x: number, option: string): void {
  if (!(Number.isFinite(x) && x > 0)) throw new EngineConfigError(option, `must be finite and > 0, got ${x}`);
}

/** A copy the caller cannot mutate behind the engine's back. */
export function snapshot(v: ScalarOrMap): ScalarOrMap {
  return typeof v === 'number' ? v : v.slice();
}
