import { describe, expect, it } from 'vitest';
import { pcg, seededState } from '../../src/engine/noise.js';
import { decodeFloat32 } from '../../src/model/base64.js';
import { readJson } from './helpers/fixtures.js';

interface Vectors {
  pcg: [number, number][];
  states: { seed: number; height: number; width: number; channels: number; noise_level: number; state: string }[];
}

const vectors = readJson('noise_vectors.json') as Vectors;

describe('seeded noise vs the Python test vectors (bit for bit)', () => {
  it('pcg hash', () => {
    expect(vectors.pcg.length).toBeGreaterThan(0);
    for (const [input, output] of vectors.pcg) expect(pcg(input)).toBe(output);
  });

  it.each(vectors.states.map((s) => [`seed ${s.seed} ${s.channels}x${s.height}x${s.width} level ${s.noise_level}`, s] as const))('%s', (_t, s) => {
    const expected = decodeFloat32(s.state, s.channels * s.height * s.width, 'state');
    const got = seededState(s.seed, s.channels, s.height, s.width, s.noise_level);
    expect(Buffer.from(got.buffer).equals(Buffer.from(expected.buffer))).toBe(true);
  });
});
