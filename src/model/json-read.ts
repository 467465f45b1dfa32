import { ModelRangeError, ModelTypeError } from '../errors.js';
import { MODEL_LIMITS } from './constants.generated.js';

// Small typed accessors for untrusted JSON: each failure names the JSON path.

export type JsonObject = { readonly [key: string]: unknown };

export function isObject(v: unknown): v is JsonObject {
  return typeof v === 'object' && v !== null && !Array.isArray(v);
}

export function asObject(v: unknown, field: string): JsonObject {
  if (!isObject(v)) throw new ModelTypeError(field, `expected an object, got ${describeValue(v)}`);
  return v;
}

export function asString(v: unknown, field: string, maxLength: number = MODEL_LIMITS.maxStringChars): string {
  if (typeof v !== 'string') throw new ModelTypeError(field, `expected a string, got ${describeValue(v)}`);
  if (v.length > maxLength) throw new ModelRangeError(field, `string of ${v.length} characters exceeds ${maxLength}`);
  return v;
}

export function asNumber(v: unknown, field: string): number {
  if (typeof v !== 'number') throw new ModelTypeError(field, `expected a number, got ${describeValue(v)}`);
  if (!Number.isFinite(v)) throw new ModelRangeError(field, 'must be finite');
  return v;
}

export function asInteger(v: unknown, field: string, min: number, max: number): number {
  const n = asNumber(v, field);
  if (!Number.isInteger(n)) throw new ModelTypeError(field, `expected an integer, got ${n}`);
  if (n < min || n > max) throw new ModelRangeError(field, `${n} is outside [${min}, ${max}]`);
  return n;
}

export function asArray(v: unknown, field: string, maxLength: number): readonly unknown[] {
  if (!Array.isArray(v)) throw new ModelTypeError(field, `expected an array, got ${describeValue(v)}`);
  if (v.length > maxLength) throw new ModelRangeError(field, `array of ${v.length} entries exceeds ${maxLength}`);
  return v;
}

export function describeValue(v: unknown): string {
  if (v === null) return 'null';
  if (Array.isArray(v)) return 'an array';
  return typeof v;
}
