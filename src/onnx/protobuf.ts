import { OnnxGraphError } from '../errors.js';

// A minimal reader of the protocol-buffers wire format, for field.onnx (onnx-graph.ts), built
// for hostile bytes: every length is checked against the bytes left, a varint is at most 10
// bytes, groups and unknown wire types are refused, and a message holds at most MAX_FIELDS
// fields, so no input makes it loop long or allocate more than the file.

export const VARINT = 0;
export const FIXED64 = 1;
export const BYTES = 2;
export const FIXED32 = 5;

/** More fields than any field graph has (its largest message has a few dozen). */
export const MAX_FIELDS = 1 << 16;

export interface WireField {
  /** Field number. */
  readonly no: number;
  readonly wire: typeof VARINT | typeof FIXED64 | typeof BYTES | typeof FIXED32;
  /** A varint's value; Infinity when it exceeds 2^53 - 1 (negative int64s included), which no checked field holds. */
  readonly int: number;
  /** The payload of BYTES, FIXED64 and FIXED32 fields, a VARINT's own bytes (views into the file, not copies). */
  readonly bytes: Uint8Array;
}

/** Reads a varint at `pos`: [value, next position]. */
export function readVarint(buf: Uint8Array, pos: number, where: string): [number, number] {
  let value = 0;
  let scale = 1;
  for (let i = 0; i < 10; i++) {
    const b = buf[pos + i];
    if (b === undefined) throw new OnnxGraphError(`${where}: truncated varint at byte ${pos}`);
    value += (b & 0x7f) * scale;
    scale *= 128;
    if (b < 0x80) return [value > Number.MAX_SAFE_INTEGER ? Number.POSITIVE_INFINITY : value, pos + i + 1];
  }
  throw new OnnxGraphError(`${where}: varint longer than 10 bytes at byte ${pos}`);
}

/** The fields of one message, in file order. */
export function readFields(buf: Uint8Array, where: string): WireField[] {
  const out: WireField[] = [];
  let pos = 0;
  while (pos < buf.length) {
    if (out.length >= MAX_FIELDS) throw new OnnxGraphError(`${where}: more than ${MAX_FIELDS} fields`);
    const [tag, afterTag] = readVarint(buf, pos, where);
    const no = Math.floor(tag / 8);
    const wire = tag % 8;
    if (no < 1 || no > 0x1fffffff) throw new OnnxGraphError(`${where}: invalid field number at byte ${pos}`);
    pos = afterTag;
    if (wire === VARINT) {
      const [int, next] = readVarint(buf, pos, where);
      out.push({ no, wire, int, bytes: buf.subarray(pos, next) });
      pos = next;
    } else if (wire === BYTES || wire === FIXED64 || wire === FIXED32) {
      let length = wire === FIXED64 ? 8 : 4;
      if (wire === BYTES) [length, pos] = readVarint(buf, pos, where);
      if (length > buf.length - pos) throw new OnnxGraphError(`${where}: field ${no} runs ${length} bytes past the end (byte ${pos})`);
      out.push({ no, wire, int: 0, bytes: buf.subarray(pos, pos + length) });
      pos += length;
    } else {
      throw new OnnxGraphError(`${where}: wire type ${wire} of field ${no} is not supported`);
    }
  }
  return out;
}

/** Packed or unpacked repeated varints of one field. */
export function varints(f: WireField, where: string): number[] {
  if (f.wire === VARINT) return [f.int];
  if (f.wire !== BYTES) throw new OnnxGraphError(`${where}: field ${f.no} has wire type ${f.wire}, expected varints`);
  const out: number[] = [];
  for (let pos = 0; pos < f.bytes.length; ) {
    if (out.length >= MAX_FIELDS) throw new OnnxGraphError(`${where}: too many packed values`);
    const [v, next] = readVarint(f.bytes, pos, where);
    out.push(v);
    pos = next;
  }
  return out;
}

/** Packed or unpacked signed int64 varints (two's complement) as bigints: int64_data tensor values. */
export function int64s(f: WireField, where: string): bigint[] {
  if (f.wire !== VARINT && f.wire !== BYTES) throw new OnnxGraphError(`${where}: field ${f.no} has wire type ${f.wire}, expected varints`);
  // `int` has lost the sign and the high bits, so the varints are decoded again from their bytes.
  const out: bigint[] = [];
  for (let pos = 0; pos < f.bytes.length; ) {
    if (out.length >= MAX_FIELDS) throw new OnnxGraphError(`${where}: too many packed values`);
    let v = 0n;
    let i = 0;
    for (; ; i++) {
      const b = f.bytes[pos + i];
      if (b === undefined || i >= 10) throw new OnnxGraphError(`${where}: malformed varint`);
      v |= BigInt(b & 0x7f) << BigInt(7 * i);
      if (b < 0x80) break;
    }
    out.push(BigInt.asIntN(64, v));
    pos += i + 1;
  }
  return out;
}

/** A field's UTF-8 string (names, op types, domains); invalid UTF-8 is an error. */
export function text(f: WireField, where: string): string {
  if (f.wire !== BYTES) throw new OnnxGraphError(`${where}: field ${f.no} has wire type ${f.wire}, expected a string`);
  try {
    return new TextDecoder('utf-8', { fatal: true }).decode(f.bytes);
  } catch {
    throw new OnnxGraphError(`${where}: field ${f.no} is not valid UTF-8`);
  }
}

/** A field that must be a length-delimited message or byte string. */
export function bytesOf(f: WireField, where: string): Uint8Array {
  if (f.wire !== BYTES) throw new OnnxGraphError(`${where}: field ${f.no} has wire type ${f.wire}, expected bytes`);
  return f.bytes;
}

/** A field that must be a single varint. */
export function intOf(f: WireField, where: string): number {
  if (f.wire !== VARINT) throw new OnnxGraphError(`${where}: field ${f.no} has wire type ${f.wire}, expected a varint`);
  return f.int;
}
