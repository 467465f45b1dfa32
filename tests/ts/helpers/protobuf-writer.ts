import { BYTES, readFields, VARINT, type WireField } from '../../../src/onnx/protobuf.js';

// Test-only: re-encodes protobuf fields, to build field.onnx variants (an edited shape, an
// extra node, data in float_data...) from a real exported file. Reading uses the runtime's
// own reader; the writer is the plain wire format.

export function varint(n: number | bigint): number[] {
  let v = BigInt.asUintN(64, BigInt(n));
  const out: number[] = [];
  do {
    const b = Number(v & 0x7fn);
    v >>= 7n;
    out.push(v > 0n ? b | 0x80 : b);
  } while (v > 0n);
  return out;
}

/** One field: a varint value, or a length-delimited payload. */
export function field(no: number, value: number | bigint | Uint8Array | string): Uint8Array {
  if (typeof value === 'number' || typeof value === 'bigint') return Uint8Array.from([...varint(no * 8 + VARINT), ...varint(value)]);
  const payload = typeof value === 'string' ? new TextEncoder().encode(value) : value;
  return concat([Uint8Array.from([...varint(no * 8 + BYTES), ...varint(payload.length)]), payload]);
}

export function concat(parts: readonly Uint8Array[]): Uint8Array {
  const out = new Uint8Array(parts.reduce((n, p) => n + p.length, 0));
  let o = 0;
  for (const p of parts) {
    out.set(p, o);
    o += p.length;
  }
  return out;
}

/** A field exactly as read (tag and payload re-encoded). */
export function encodeField(f: WireField): Uint8Array {
  const tag = Uint8Array.from(varint(f.no * 8 + f.wire));
  if (f.wire === BYTES) return concat([tag, Uint8Array.from(varint(f.bytes.length)), f.bytes]);
  return concat([tag, f.bytes]);
}

/**
 * `buf` with every field at `path` (field numbers from the top level down; every occurrence
 * at each level) replaced by the fields `edit` returns (none: removed). `index` counts the
 * matches within one parent message.
 */
export function rewrite(buf: Uint8Array, path: readonly number[], edit: (f: WireField, index: number) => Uint8Array[]): Uint8Array {
  const [head, ...rest] = path;
  let index = 0;
  return concat(
    readFields(buf, 'test').flatMap((f) => {
      if (f.no !== head) return [encodeField(f)];
      if (rest.length === 0) return edit(f, index++);
      return [field(f.no, rewrite(f.bytes, rest, edit))];
    }),
  );
}

/** Appends fields to the message(s) at `path` (empty path: the top level). */
export function append(buf: Uint8Array, path: readonly number[], extra: readonly Uint8Array[]): Uint8Array {
  const [head, ...rest] = path;
  if (head === undefined) return concat([buf, ...extra]);
  return rewrite(buf, [head], (f) => [field(f.no, append(f.bytes, rest, extra))]);
}
