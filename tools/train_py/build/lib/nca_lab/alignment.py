"""The perception angle map of docs/method.md ("Rotation and alignment of the perception"):
theta(x, y) = rotation + alpha(x, y), alpha from an alignment field. The twin of src/engine/alignment.ts;
tests/fixtures/alignment.json (written by nca-fixtures) holds both to the same float32 values.

Why per-cell Python floats and math.atan2 rather than numpy: the TypeScript side computes in float64
with Math.atan2 and rounds once to float32, and numpy's vectorised transcendental functions may use
SIMD implementations that differ from the C library's in the last bit; math.atan2 is the C
library's, and the arithmetic around it is written in the same order as src/engine/alignment.ts.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
import torch

ALIGNMENTS = ("cartesian", "polar", "bipolar")
# Largest |rotation| in degrees accepted (src/engine/alignment.ts MAX_ROTATION_DEGREES): any angle is
# allowed, but a huge one is a typo, and loses precision.
MAX_ROTATION_DEGREES = 360_000


def perception_angles(alignment: str, rotation_degrees: float, height: int, width: int) -> float | torch.Tensor:
    """The perception angle in radians for a rotation in degrees and an alignment on a height x width
    grid: a Python float for 'cartesian' (one angle for all cells, not rounded, as the TypeScript
    returns it), else a float32 tensor [H, W] (rows top to bottom), computed in float64 and rounded
    once to float32. Pass it to NoiseNCA.field / step / rollout as `angle`."""
    if alignment not in ALIGNMENTS:
        raise ValueError(f"alignment must be one of {', '.join(ALIGNMENTS)}, got {alignment!r}")
    if (
        isinstance(rotation_degrees, bool)
        or not isinstance(rotation_degrees, numbers.Real)
        or not (math.isfinite(rotation_degrees) and abs(rotation_degrees) <= MAX_ROTATION_DEGREES)
    ):
        raise ValueError(f"rotation must be a finite number of degrees in [-{MAX_ROTATION_DEGREES}, {MAX_ROTATION_DEGREES}], got {rotation_degrees!r}")
    for name, n in (("height", height), ("width", width)):
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
            raise ValueError(f"{name} must be a positive integer, got {n!r}")
    rotation = float(rotation_degrees) * math.pi / 180
    if alignment == "cartesian":
        return rotation
    out = np.empty((height, width), np.float64)
    for y in range(height):
        for x in range(width):
            out[y, x] = rotation + _alignment_angle(alignment, x + 0.5, y + 0.5, width, height)
    return torch.from_numpy(out.astype(np.float32))  # the one rounding


def _alignment_angle(alignment: str, px: float, py: float, width: int, height: int) -> float:
    """alpha = atan2(u_x, u_y) for the field's direction u at the cell centre (px, py); 0 where u is
    zero (atan2(0, 0) = 0) or undefined (a cell centre on a pole)."""
    if alignment == "polar":
        return math.atan2(px - width / 2, py - height / 2)
    # Poles at (W/4, H/2) and (3W/4, H/2): u = v1 / |v1|^2 + v2 / |v2|^2, v1 from the left pole, v2 towards the right one.
    v1x = px - width / 4
    v1y = py - height / 2
    v2x = 3 * width / 4 - px
    v2y = height / 2 - py
    n1 = v1x * v1x + v1y * v1y
    n2 = v2x * v2x + v2y * v2y
    if n1 == 0 or n2 == 0:
        return 0.0
    return math.atan2(v1x / n1 + v2x / n2, v1y / n1 + v2y / n2)
