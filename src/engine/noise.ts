// The seeded initial state of docs/noise.md, bit for bit: uint32 arithmetic only
// (Math.imul and >>> 0 wrap exactly like WGSL u32 and NumPy uint32).

/** PCG-RXS-M-XS hash of a uint32 (Jarzynski & Olano 2020). */
export function pcg(v: number): number {
  const state = (Math.imul(v >>> 0, 747796405) + 2891336453) >>> 0;
  const word = Math.imul(((state >>> ((state >>> 28) + 4)) ^ state) >>> 0, 277803737) >>> 0;
  return ((word >>> 22) ^ word) >>> 0;
}

const TWO_POW_MINUS_24 = 2 ** -24;

/**
 * The seed's value of channel c at cell p (row-major y * width + x) of a state with this
 * many channels: (u - 0.5) * noise_level, u from the hash. seedHash is pcg(seed).
 */
export function seededValue(seedHash: number, p: number, c: number, channels: number, noiseLevel: number): number {
  const index = (Math.imul(p, channels) + c) >>> 0;
  const bits = pcg((index + seedHash) >>> 0);
  // bits >>> 8 has 24 bits, so the float32 conversion and the scale are exact,
  // and so is u - 0.5; the product is the one rounding.
  const u = (bits >>> 8) * TWO_POW_MINUS_24;
  return Math.fround((u - 0.5) * Math.fround(noiseLevel));
}

/** Seeded state, C x H x W float32 (seededValue of every cell and channel). */
export function seededState(seed: number, channels: number, height: number, width: number, noiseLevel: number): Float32Array {
  const out = new Float32Array(channels * height * width);
  const seedHash = pcg(seed >>> 0);
  const plane = height * width;
  for (let p = 0; p < plane; p++) {
    for (let c = 0; c < channels; c++) out[c * plane + p] = seededValue(seedHash, p, c, channels, noiseLevel);
  }
  return out;
}
