import { EngineConfigError } from '../errors.js';
import type { ScalarOrMap } from './params.js';

// The perception angle map of docs/method.md ("Rotation and alignment of the perception"):
// theta(x, y) = rotation + alpha(x, y), alpha from an alignment field. The twin of
// tools/train_py/nca_lab/alignment.py; tests/fixtures/alignment.json holds both to the same float32s.

export const ALIGNMENTS = ['cartesian', 'polar', 'bipolar'] as const;
export type Alignment = (typeof ALIGNMENTS)[number];

export function isAlignment(v: unknown): v is Alignment {
  return typeof v === 'string' && (ALIGNMENTS as readonly string[]).includes(v);
}

/** Largest |rotation| in degrees accepted (any angle is allowed, but a huge one is a typo, and loses precision). */
export const MAX_ROTATION_DEGREES = 360_000;

/**
 * The perception angle in radians for a rotation in degrees and an alignment on a width x height
 * grid: a number for 'cartesian' (one angle for all cells), else an H x W map (row-major, y down),
 * computed in float64 and rounded once to float32, as alignment.py does.
 */
export function perceptionAngles(alignment: Alignment, rotationDegrees: number, width: number, height: number): ScalarOrMap {
  if (!isAlignment(alignment)) throw new EngineConfigError('alignment', `must be one of ${ALIGNMENTS.join(', ')}, got ${JSON.stringify(alignment)}`);
  if (!(Number.isFinite(rotationDegrees) && Math.abs(rotationDegrees) <= MAX_ROTATION_DEGREES)) {
    throw new EngineConfigError('rotation', `must be a finite number of degrees in [-${MAX_ROTATION_DEGREES}, ${MAX_ROTATION_DEGREES}], got ${rotationDegrees}`);
  }
  const rotation = (rotationDegrees * Math.PI) / 180;
  if (alignment === 'cartesian') return rotation;
  const out = new Float32Array(width * height);
  for (let y = 0; y < height; y++) {
    for (let x = 0; x < width; x++) out[y * width + x] = rotation + alignmentAngle(alignment, x + 0.5, y + 0.5, width, height);
  }
  return out;
}

/** alpha = atan2(u_x, u_y) for the field's direction u at the cell centre (px, py); 0 where u is zero or undefined. */
function alignmentAngle(alignment: 'polar' | 'bipolar', px: number, py: number, width: number, height: number): number {
  if (alignment === 'polar') return Math.atan2(px - width / 2, py - height / 2);
  // Poles at (W/4, H/2) and (3W/4, H/2): u = v1 / |v1|^2 + v2 / |v2|^2, v1 from the left pole, v2 towards the right one.
  const v1x = px - width / 4;
  const v1y = py - height / 2;
  const v2x = (3 * width) / 4 - px;
  const v2y = height / 2 - py;
  const n1 = v1x * v1x + v1y * v1y;
  const n2 = v2x * v2x + v2y * v2y;
  if (n1 === 0 || n2 === 0) return 0;
  return Math.atan2(v1x / n1 + v2x / n2, v1y / n1 + v2y / n2);
}
