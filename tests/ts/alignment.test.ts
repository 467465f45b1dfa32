import { describe, expect, it } from 'vitest';
import { ALIGNMENTS, type Alignment, isAlignment, MAX_ROTATION_DEGREES, perceptionAngles } from '../../src/engine/alignment.js';
import { EngineConfigError } from '../../src/errors.js';
import { decodeFloat32 } from '../../src/model/base64.js';
import { readJson } from './helpers/fixtures.js';

// src/engine/alignment.ts against tests/fixtures/alignment.json, written by nca-fixtures from its twin
// nca_lab/alignment.py (docs/method.md, "Rotation and alignment of the perception"). Both compute
// in float64 with the same formulas in the same order (atan2 from each language's C library
// or its equivalent) and round once to float32, so the maps must be the same float32s.

interface AlignmentCase {
  readonly alignment: Alignment;
  readonly rotation_degrees: number;
  readonly height: number;
  readonly width: number;
  readonly angle: number | { readonly map: string };
}
interface AlignmentFixture {
  readonly version: number;
  readonly alignments: readonly string[];
  readonly max_rotation_degrees: number;
  readonly cases: readonly AlignmentCase[];
}

const fixture = readJson('alignment.json') as AlignmentFixture;

describe('perception angle maps (src/engine/alignment.ts) vs tests/fixtures/alignment.json', () => {
  it('has the same alignments and rotation limit, and covers each alignment on odd and even grids', () => {
    expect(fixture.version).toBe(1);
    expect(fixture.alignments).toEqual([...ALIGNMENTS]);
    expect(fixture.max_rotation_degrees).toBe(MAX_ROTATION_DEGREES);
    for (const a of ALIGNMENTS) {
      const sides = fixture.cases.filter((c) => c.alignment === a).flatMap((c) => [c.width % 2, c.height % 2]);
      expect(new Set(sides), a).toEqual(new Set([0, 1]));
    }
  });

  it.each(fixture.cases.map((c) => [`${c.alignment} ${c.rotation_degrees} deg on ${c.width} x ${c.height}`, c] as const))('%s', (_title, c) => {
    const got = perceptionAngles(c.alignment, c.rotation_degrees, c.width, c.height);
    if (typeof c.angle === 'number') {
      // cartesian: one angle, rotation * pi / 180 in float64 on both sides, not rounded.
      expect(got).toBe(c.angle);
      return;
    }
    expect(got).toBeInstanceOf(Float32Array);
    const want = decodeFloat32(c.angle.map, c.width * c.height, 'angle');
    const gotMap = got as Float32Array;
    expect(gotMap.length).toBe(want.length);
    const differing = [...want.keys()].filter((i) => !Object.is(gotMap[i], want[i])).map((i) => `${i}: ${gotMap[i]} != ${want[i]}`);
    expect(differing).toEqual([]);
  });

  it('refuses an unknown alignment and a rotation that is not finite or beyond the limit', () => {
    expect(isAlignment('spiral')).toBe(false);
    // @ts-expect-error an unknown alignment name is a runtime error too
    expect(() => perceptionAngles('spiral', 0, 4, 4)).toThrow(EngineConfigError);
    for (const r of [Number.NaN, Number.POSITIVE_INFINITY, MAX_ROTATION_DEGREES + 1, -MAX_ROTATION_DEGREES - 1]) {
      expect(() => perceptionAngles('polar', r, 4, 4)).toThrow(EngineConfigError);
    }
    expect(perceptionAngles('cartesian', -MAX_ROTATION_DEGREES, 4, 4)).toBe((-MAX_ROTATION_DEGREES * Math.PI) / 180);
  });
});
