import { ModelDataError } from '../errors.js';

// A strict RFC 4648 decoder (standard alphabet, padding required): atob() is lenient
// about whitespace and missing padding, which would hide truncated exports.

const ALPHABET = 'ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/';
const LOOKUP = new Int16Array(128).fill(-1);
for (let i = 0; i < ALPHABET.length; i++) LOOKUP[ALPHABET.charCodeAt(i)] = i;

function sextet(text: string, i: number, field: string): number {
  const code = text.charCodeAt(i);
  const v = code < 128 ? (LOOKUP[code] ?? -1) : -1;
  if (v < 0) throw new ModelDataError(field, `invalid base64 character at offset ${i}`);
  return v;
}

/** Decodes standard padded base64; throws ModelDataError naming `field` on any defect. */
export function decodeBase64(text: string, field: string): Uint8Array {
  if (text.length % 4 !== 0) {
    throw new ModelDataError(field, `base64 length ${text.length} is not a multiple of 4 (truncated?)`);
  }
  const pad = text.endsWith('==') ? 2 : text.endsWith('=') ? 1 : 0;
  const out = new Uint8Array((text.length / 4) * 3 - pad);
  let o = 0;
  for (let i = 0; i < text.length; i += 4) {
    const last = i + 4 === text.length;
    const a = sextet(text, i, field);
    const b = sextet(text, i + 1, field);
    const c = last && pad === 2 ? 0 : sextet(text, i + 2, field);
    const d = last && pad >= 1 ? 0 : sextet(text, i + 3, field);
    const n = (a << 18) | (b << 12) | (c << 6) | d;
    out[o++] = (n >> 16) & 255;
    if (o < out.length) out[o++] = (n >> 8) & 255;
    if (o < out.length) out[o++] = n & 255;
  }
  return out;
}

/** Decodes base64 of little-endian float32 values; the byte count must be `4 * count`. */
export function decodeFloat32(text: string, count: number, field: string): Float32Array {
  const bytes = decodeBase64(text, field);
  if (bytes.length !== count * 4) {
    throw new ModelDataError(field, `decoded ${bytes.length} bytes, expected ${count * 4} (${count} float32)`);
  }
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const out = new Float32Array(count);
  for (let i = 0; i < count; i++) out[i] = view.getFloat32(i * 4, true);
  return out;
}

/** Encodes float32 values as padded base64 of their little-endian bytes (for tests and tools). */
export function encodeFloat32(values: Float32Array): string {
  const bytes = new Uint8Array(values.length * 4);
  const view = new DataView(bytes.buffer);
  for (const [i, v] of values.entries()) view.setFloat32(i * 4, v, true);
  let out = '';
  for (let i = 0; i < bytes.length; i += 3) {
    const a = bytes[i] ?? 0;
    const b = bytes[i + 1] ?? 0;
    const c = bytes[i + 2] ?? 0;
    const n = (a << 16) | (b << 8) | c;
    out += ALPHABET[(n >> 18) & 63];
    out += ALPHABET[(n >> 12) & 63];
    out += i + 1 < bytes.length ? ALPHABET[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.length ? ALPHABET[n & 63] : '=';
  }
  return out;
}
