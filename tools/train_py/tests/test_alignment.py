"""nca_lab/alignment.py, the perception angle maps of docs/method.md ("Rotation and alignment of the
perception"): the fields point where the spec says, they are computed in float64 and rounded once,
bad input is refused, and tests/fixtures/alignment.json (which src/engine/alignment.ts is held to) is theirs."""

from __future__ import annotations

import base64
import json
import math

import numpy as np
import pytest
import torch

from nca_lab.alignment import ALIGNMENTS, MAX_ROTATION_DEGREES, perception_angles

from conftest import REPO


def _frame_y(theta: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The frame's y axis e_y' = (sin theta, cos theta) on the screen (x right, y down)."""
    t = theta.double()
    return torch.sin(t), torch.cos(t)


def test_cartesian_is_one_unrounded_angle():
    assert ALIGNMENTS == ("cartesian", "polar", "bipolar")
    for deg in (0, 30.0, -135.0, 359999.5):
        theta = perception_angles("cartesian", deg, 7, 5)
        assert type(theta) is float and theta == deg * math.pi / 180


def _alpha64(alignment: str, h: int, w: int) -> np.ndarray:
    """The spec's alpha in float64, computed independently (numpy, vectorised); 0 where u is 0 or undefined."""
    y, x = np.meshgrid(np.arange(h) + 0.5, np.arange(w) + 0.5, indexing="ij")
    if alignment == "polar":
        return np.arctan2(x - w / 2, y - h / 2)
    v1, v2 = (x - w / 4, y - h / 2), (3 * w / 4 - x, h / 2 - y)
    n1, n2 = v1[0] ** 2 + v1[1] ** 2, v2[0] ** 2 + v2[1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = np.arctan2(v1[0] / n1 + v2[0] / n2, v1[1] / n1 + v2[1] / n2)
    return np.where((n1 == 0) | (n2 == 0), 0.0, alpha)


@pytest.mark.parametrize("alignment", ["polar", "bipolar"])
@pytest.mark.parametrize("h,w", [(7, 5), (8, 6), (9, 9), (5, 6), (24, 32)])
@pytest.mark.parametrize("deg", [0.0, 30.0, -135.0, 7200.5])
def test_maps_are_rotation_plus_the_alignment_rounded_once_to_float32(alignment, h, w, deg):
    theta = perception_angles(alignment, deg, h, w)
    assert theta.dtype == torch.float32 and theta.shape == (h, w)
    exact = deg * math.pi / 180 + _alpha64(alignment, h, w)
    # one rounding of the float64 sum: within half a float32 ulp of it (two roundings could be a whole ulp off)
    half_ulp = np.spacing(np.abs(theta.numpy())).astype(np.float64) / 2
    assert (np.abs(theta.numpy().astype(np.float64) - exact) <= half_ulp * (1 + 1e-6)).all()


def test_polar_points_down_away_from_the_centre():
    theta = perception_angles("polar", 0.0, 9, 9)  # centre (4.5, 4.5) is the centre of cell (4, 4)
    assert theta[4, 4] == 0.0  # u = 0: alpha = 0
    sx, sy = _frame_y(theta)
    ys, xs = torch.meshgrid(torch.arange(9.0) + 0.5 - 4.5, torch.arange(9.0) + 0.5 - 4.5, indexing="ij")
    r = torch.hypot(xs, ys)
    away = r > 0
    assert torch.allclose(sx[away], (xs / r)[away].double(), atol=1e-6) and torch.allclose(sy[away], (ys / r)[away].double(), atol=1e-6)
    assert theta[4, 8] == pytest.approx(math.pi / 2) and theta[8, 4] == 0.0 and abs(theta[0, 4]) == pytest.approx(math.pi)


def test_bipolar_runs_from_the_left_pole_to_the_right_one():
    h, w = 5, 6  # poles (1.5, 2.5) and (4.5, 2.5): the centres of cells (1, 2) and (4, 2)
    theta = perception_angles("bipolar", 30.0, h, w)
    assert theta[2, 1] == theta[2, 4] == np.float32(math.pi / 6)  # undefined on a pole: alpha = 0
    sx, sy = _frame_y(perception_angles("bipolar", 0.0, 11, 16))  # the axis y = 5.5 is row 5; poles at x = 4 and 12
    # on the axis between the poles "down" points right, from the left pole towards the right one
    assert torch.allclose(sx[5, 4:12], torch.ones(8, dtype=torch.float64)) and (sy[5, 4:12].abs() < 1e-7).all()
    # outside them the field lines come back: left of the left pole and right of the right pole "down" points left
    assert torch.allclose(sx[5, 0:4], -torch.ones(4, dtype=torch.float64)) and torch.allclose(sx[5, 12:16], -torch.ones(4, dtype=torch.float64))
    # mirror symmetric about the axis y = H/2: e_y' mirrors too
    assert torch.allclose(sx, sx.flip(0), atol=1e-6) and torch.allclose(sy, -sy.flip(0), atol=1e-6)


def test_the_direction_is_the_fields_own():
    """alpha = atan2(u_x, u_y), so e_y' = u / |u| for the spec's u, cell by cell."""
    h, w = 10, 16  # no cell centre on a pole
    sx, sy = _frame_y(perception_angles("bipolar", 0.0, h, w))
    for y in range(h):
        for x in range(w):
            p = np.array([x + 0.5, y + 0.5])
            v1, v2 = p - (w / 4, h / 2), (3 * w / 4, h / 2) - p
            u = v1 / (v1 @ v1) + v2 / (v2 @ v2)
            assert np.allclose([sx[y, x], sy[y, x]], u / np.linalg.norm(u), atol=1e-6)


@pytest.mark.parametrize(
    "args,match",
    [
        (("radial", 0.0, 5, 5), "alignment must be one of cartesian, polar, bipolar"),
        (("Polar", 0.0, 5, 5), "alignment must be one of"),
        (("polar", float("nan"), 5, 5), "rotation must be a finite number"),
        (("polar", float("inf"), 5, 5), "rotation must be a finite number"),
        (("cartesian", MAX_ROTATION_DEGREES + 1, 5, 5), "rotation must be a finite number of degrees in \\[-360000, 360000\\]"),
        (("cartesian", -MAX_ROTATION_DEGREES - 0.5, 5, 5), "rotation must be"),
        (("polar", True, 5, 5), "rotation must be"),
        (("polar", "30", 5, 5), "rotation must be"),
        (("polar", 0.0, 0, 5), "height must be a positive integer"),
        (("bipolar", 0.0, 5, 2.0), "width must be a positive integer"),
    ],
)
def test_bad_input_is_refused_with_a_clear_error(args, match):
    with pytest.raises(ValueError, match=match):
        perception_angles(*args)


def test_the_limits_are_accepted():
    assert perception_angles("cartesian", MAX_ROTATION_DEGREES, 1, 1) == MAX_ROTATION_DEGREES * math.pi / 180
    assert perception_angles("polar", -MAX_ROTATION_DEGREES, 1, 1).shape == (1, 1)


def test_the_committed_fixture_is_what_alignment_py_computes():
    doc = json.loads((REPO / "tests/fixtures/alignment.json").read_text())
    assert doc["alignments"] == list(ALIGNMENTS) and doc["max_rotation_degrees"] == MAX_ROTATION_DEGREES
    grids = {(c["height"], c["width"]) for c in doc["cases"]}
    assert any(h != w for h, w in grids) and any(h % 2 and w % 2 for h, w in grids) and {c["alignment"] for c in doc["cases"]} == set(ALIGNMENTS)
    for c in doc["cases"]:
        want = perception_angles(c["alignment"], c["rotation_degrees"], c["height"], c["width"])
        if c["alignment"] == "cartesian":
            assert c["angle"] == want
        else:
            got = np.frombuffer(base64.b64decode(c["angle"]["map"]), "<f4").reshape(c["height"], c["width"])
            assert np.array_equal(got.view(np.uint32), want.numpy().view(np.uint32)), c  # bit for bit, signed zeros too
