import { sha256 } from '@noble/hashes/sha2.js';
import { bytesToHex } from '@noble/hashes/utils.js';
import { OnnxDigestError } from '../errors.js';

// files.onnx_sha256 against the fetched field.onnx. @noble/hashes rather than crypto.subtle,
// which exists only in secure contexts: a demo served over plain http from a LAN address
// would otherwise be unable to load any model. Synchronous, ~1 ms for a 30 KB file.

/** The lowercase hex SHA-256 of `bytes`. */
export function sha256Hex(bytes: Uint8Array): string {
  return bytesToHex(sha256(bytes));
}

/** Throws OnnxDigestError unless `onnx` hashes to `expected` (64 lowercase hex digits). */
export function checkOnnxDigest(onnx: Uint8Array, expected: string): void {
  const actual = sha256Hex(onnx);
  if (actual !== expected) throw new OnnxDigestError(expected, actual);
}
