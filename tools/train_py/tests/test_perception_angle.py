"""The perception angle of the model (docs/method.md, "Rotation and alignment of the perception"):
the Sobel pair is read in a frame turned by theta after the spacing, identity and Laplacian unchanged;
a scalar angle runs on the fast path (rotated stencils), a map per pixel; angle 0 is the plain model
bit for bit; and the convention (positive theta turns the texture counter-clockwise on the screen,
y down) is checked physically with 90-degree turns of the grid, under which Sobel is exact."""

from __future__ import annotations

import base64
import json
import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from nca_lab.alignment import perception_angles
from nca_lab.fixtures import GOLDEN_HEIGHT, GOLDEN_SEED, GOLDEN_STEPS, GOLDEN_WIDTH, ROTATED, _spacing_map, golden_angle, golden_model
from nca_lab.model import LAPLACIAN_SPLITS, NCAConfig, NoiseNCA, circular_pad, raw_stencils
from nca_lab.tableaux import TABLEAUX

from conftest import REPO, active_model


def _map(value: float, h: int, w: int) -> torch.Tensor:
    return torch.full((1, 1, h, w), value)


def _smooth_angle(h: int, w: int) -> torch.Tensor:
    y, x = torch.meshgrid(torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij")
    return (2.5 * torch.sin(x / 3.0) + torch.cos(y / 2.0))[None, None]


def _direct_features(s, dx, dy, angle, split="separable"):
    """The spec's perception computed from scratch: gx, gy from the raw Sobel stencils and the
    spacing, then turned; identity and Laplacian as without an angle. [B, C, 4, H, W]."""
    b, c, h, w = s.shape
    raw = F.conv2d(circular_pad(s), raw_stencils(split).to(s).repeat(c, 1, 1).unsqueeze(1), groups=c).view(b, c, 5, h, w)
    dx, dy, angle = (torch.as_tensor(v, dtype=s.dtype).expand(b, 1, h, w) for v in (dx, dy, angle))
    gx, gy = raw[:, :, 1] / dx, raw[:, :, 2] / dy
    cos, sin = torch.cos(angle), torch.sin(angle)
    return torch.stack([raw[:, :, 0], cos * gx - sin * gy, sin * gx + cos * gy, raw[:, :, 3] / dx**2 + raw[:, :, 4] / dy**2], dim=2)


@pytest.mark.parametrize("split", LAPLACIAN_SPLITS)
@pytest.mark.parametrize("spacing", ["unit", "scalar", "map"])
@pytest.mark.parametrize("angle", [0.7, -2.3, "map"])
def test_perception_is_the_turned_gradient(split, spacing, angle):
    m = NoiseNCA(NCAConfig(laplacian_split=split)).double()
    s = m.seed(3, 2, 10, 13).double()
    dx, dy = {"unit": (1.0, 1.0), "scalar": (0.6, 1.7), "map": (_map(0.6, 10, 13).double() + 0.1 * torch.rand(1, 1, 10, 13, dtype=torch.float64), 1.7)}[spacing]
    theta = _smooth_angle(10, 13).double() if angle == "map" else angle
    got = m.perceive(s, dx, dy, theta).view(2, 12, 4, 10, 13)
    want = _direct_features(s, dx, dy, theta, split)
    assert torch.allclose(got, want, atol=1e-12)
    plain = m.perceive(s, dx, dy).view(2, 12, 4, 10, 13)
    # (the plain scalar path builds its stencils in float32, the rotated one in float64: hence rtol)
    assert torch.equal(got[:, :, 0], plain[:, :, 0]) and torch.allclose(got[:, :, 3], plain[:, :, 3], rtol=1e-6, atol=1e-6)
    assert (got[:, :, 1:3] - plain[:, :, 1:3]).abs().max() > 1.0  # and the Sobel pair did turn


@pytest.mark.parametrize("dx,dy", [(1.0, 1.0), (0.5, 2.0)])
@pytest.mark.parametrize("angle", [0.7, -2.3, math.pi])
def test_fast_path_equals_the_per_pixel_path_with_gradients(dx, dy, angle):
    """A scalar angle runs as rotated stencils on fast_field; a constant map of it runs per pixel."""
    m = active_model().double()
    s = m.seed(2, 2, 9, 11).double().requires_grad_(True)
    ref = m.field_reference(s, _map(dx, 9, 11).double(), dy, torch.full((9, 11), angle, dtype=torch.float64))
    weight = torch.randn_like(ref)
    g_ref = torch.autograd.grad((ref * weight).sum(), [s, *m.parameters()])
    fast = m.field(s, dx, dy, angle)
    g_fast = torch.autograd.grad((fast * weight).sum(), [s, *m.parameters()])
    assert torch.allclose(fast, ref, atol=1e-12)
    for a, b in zip(g_fast, g_ref):
        assert torch.allclose(a, b, atol=1e-10)
    with torch.no_grad():
        assert torch.allclose(m.float().field(s.detach().float(), dx, dy, angle), ref.detach().float(), atol=1e-5)  # float32 too


def test_angle_zero_is_the_plain_model_bit_for_bit():
    m = golden_model()
    s = m.seed(GOLDEN_SEED, 2, GOLDEN_HEIGHT, GOLDEN_WIDTH)
    dx = _spacing_map(1.0, 0.0)
    with torch.no_grad():
        for spacing in ({}, {"dx": 0.7, "dy": 1.3}, {"dx": dx, "dy": 1.3}):
            assert torch.equal(m.field(s, **spacing, angle=0.0), m.field(s, **spacing))
            assert torch.equal(m.perceive(s, **spacing, angle=0), m.perceive(s, **spacing))
            assert torch.equal(m.rollout(s, TABLEAUX["rk4"], 0.5, 3, **spacing, angle=0.0), m.rollout(s, TABLEAUX["rk4"], 0.5, 3, **spacing))
        # a map of zeros on the per-pixel path: cos 0 = 1 and sin 0 = 0 leave gx, gy exactly as they are
        zeros = torch.zeros(1, 1, GOLDEN_HEIGHT, GOLDEN_WIDTH)
        assert torch.equal(m.field(s, dx, 1.3, zeros), m.field(s, dx, 1.3))


def _turn(x: torch.Tensor, k: int) -> torch.Tensor:
    """The grid turned by k quarter turns counter-clockwise as shown on the screen (row 0 at the
    top): torch.rot90 from the H axis towards the W axis."""
    return torch.rot90(x, k, (2, 3))


def test_a_counter_clockwise_turn_of_the_state_is_undone_by_a_positive_angle():
    """A state turned counter-clockwise on the screen by 90 degrees, run with theta = +pi/2, gives the
    plain field of the unturned state, turned the same way: the model with theta reads the turned
    texture in the turned frame, so positive theta grows the texture turned counter-clockwise
    (docs/method.md). theta = -pi/2 does not (it turns the other way); the fast and the per-pixel
    paths agree; and the spacing is applied before the turn, so dx and dy trade places."""
    m = active_model(scale=0.05)
    s = m.seed(9, 1, 16, 16)
    with torch.no_grad():
        want = _turn(m.field(s, 0.8, 1.5), 1)
        turned = _turn(s, 1)
        for theta in (math.pi / 2, torch.full((16, 16), math.pi / 2)):
            assert (m.field(turned, 1.5, 0.8, theta) - want).abs().max() < 1e-5
        assert (m.field(turned, 1.5, 0.8, -math.pi / 2) - want).abs().max() > 1e-2
        # the same clockwise: theta = -pi/2; and a half turn is pi either way (any grid, not only square)
        assert (m.field(_turn(s, -1), 1.5, 0.8, -math.pi / 2) - _turn(m.field(s, 0.8, 1.5), -1)).abs().max() < 1e-5
        r = m.seed(4, 1, 10, 14)
        assert (m.field(_turn(r, 2), 0.8, 1.5, math.pi) - _turn(m.field(r, 0.8, 1.5), 2)).abs().max() < 1e-5
        # without the angle a turned state does not give the turned field (else the test shows nothing)
        assert (m.field(turned, 1.5, 0.8) - want).abs().max() > 1e-2


def test_step_and_rollout_pass_the_angle_on():
    m = active_model(scale=0.05)
    s = m.seed(1, 1, 12, 12)
    theta = _smooth_angle(12, 12)
    with torch.no_grad():
        for angle in (0.9, theta):
            one = m.step(s, TABLEAUX["euler"], 0.5, 1.0, 1.0, angle)
            assert torch.equal(one, s + 0.5 * m.field(s, angle=angle))
            two = m.rollout(s, TABLEAUX["euler"], 0.5, 2, angle=angle)
            assert torch.equal(two, m.step(one.contiguous(memory_format=torch.channels_last), TABLEAUX["euler"], 0.5, angle=angle))
            assert (two - m.rollout(s, TABLEAUX["euler"], 0.5, 2)).abs().max() > 1e-3


def _decode(data: str, shape) -> torch.Tensor:
    return torch.from_numpy(np.frombuffer(base64.b64decode(data), "<f4").copy()).view(*shape)


def test_the_rotated_golden_cases_are_meaningful():
    """golden/'s rotated cases hold the angles they name, and differ clearly (far above the engines'
    tolerance of 1e-4) from the same rollouts unrotated."""
    golden = json.loads((REPO / "tests/fixtures/golden/golden.json").read_text())
    rotated = [c for c in golden["cases"] if "angle" in c]
    assert len(rotated) == len(ROTATED) and sum(isinstance(c["angle"], dict) for c in rotated) == 2
    m = golden_model()
    initial = _decode(golden["initial"], (1, 12, GOLDEN_HEIGHT, GOLDEN_WIDTH))
    spacing = lambda v: _decode(v["map"], (1, 1, GOLDEN_HEIGHT, GOLDEN_WIDTH)) if isinstance(v, dict) else v  # noqa: E731
    for case, (solver, dt, _dx, _dy, angle) in zip(rotated, ROTATED):
        assert (case["solver"], case["dt"], case["steps"]) == (solver, dt, GOLDEN_STEPS)
        theta = spacing(case["angle"])
        if isinstance(angle, tuple):
            assert torch.equal(theta[0, 0], perception_angles(angle[0], angle[1], GOLDEN_HEIGHT, GOLDEN_WIDTH))
        else:
            assert theta == golden_angle(angle) == angle
        with torch.no_grad():
            plain = m.rollout(initial, TABLEAUX[solver], dt, GOLDEN_STEPS, dx=spacing(case["dx"]), dy=spacing(case["dy"]))
        state = _decode(case["state"], (1, 12, GOLDEN_HEIGHT, GOLDEN_WIDTH))
        assert (state - plain).abs().max() > 0.1, case["solver"]
