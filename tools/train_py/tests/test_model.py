import pytest
import torch
import torch.nn.functional as F

from nca_lab.model import LAPLACIAN_SPLITS, NCAConfig, NoiseNCA, perception_stencils
from conftest import active_model


def test_parameter_count_and_names_follow_noise_nca():
    m = NoiseNCA()
    assert sum(p.numel() for p in m.parameters()) == 5856
    assert set(m.state_dict()) == {"w1.weight", "w1.bias", "w2.weight"}
    assert torch.count_nonzero(m.w2.weight) == 0


def test_stencils_match_the_design():
    idn, sx, sy, lap = perception_stencils()
    assert torch.equal(sx, torch.tensor([[-1.0, 0, 1], [-2, 0, 2], [-1, 0, 1]]))
    assert torch.equal(sy, sx.T)
    assert torch.equal(lap, torch.tensor([[1.0, 2, 1], [2, -12, 2], [1, 2, 1]]))
    _, sx2, sy2, lap2 = perception_stencils(2.0, 0.5)
    assert torch.equal(sx2, sx / 2) and torch.equal(sy2, sy * 2)


def test_perception_is_channel_major_and_circular():
    m = NoiseNCA()
    s = torch.zeros(1, 12, 5, 6)
    s[0, 3, 0, 0] = 1.0  # a spike in a corner of channel 3
    p = m.perceive(s)
    assert p.shape == (1, 48, 5, 6)
    assert p[0, 12, 0, 0] == 1.0  # feature 4*3+0 is the identity of channel 3
    # sobel_x response wraps to the right edge: output at x = W-1 sees the spike at x = 0 on its right
    assert p[0, 13, 0, 5] == 2.0 and p[0, 13, 0, 1] == -2.0
    assert p[0, 14, 4, 0] == 2.0  # sobel_y wraps to the bottom row
    assert p[0, 15, 0, 0] == -12.0 and p[0, 15, 4, 5] == 1.0
    assert p[:, :12].abs().sum() == 0  # other channels untouched


def test_per_pixel_spacing_maps_agree_with_scalars():
    m = active_model()
    s = m.seed(1, 2, 12, 10)
    dx, dy = 1.7, 0.6
    full = lambda v: torch.full((1, 1, 12, 10), v)  # noqa: E731
    with torch.no_grad():
        assert torch.allclose(m.field(s, dx, dy), m.field(s, full(dx), full(dy)), atol=1e-5)
        # and a varying map changes the field
        varying = full(dx).clone()
        varying[..., :5] = 1.0
        assert (m.field(s, varying, full(dy)) - m.field(s, dx, dy)).abs().max() > 1e-3


def test_anisotropic_laplacian_split():
    m = NoiseNCA()
    # s = x^2 along x only. The stencils are unnormalised (4x the Laplacian, as in Noise-NCA), so
    # lap_x / dx^2 gives 4 * 2 / dx^2 in the interior and lap_y / dy^2 nothing.
    xs = torch.arange(8, dtype=torch.float32)
    s = torch.zeros(1, 12, 8, 8)
    s[0, 0] = xs[None, :] ** 2
    p = m.perceive(s, dx=0.5, dy=3.0)
    assert torch.allclose(p[0, 3, 2:6, 2:6], torch.full((4, 4), 4 * 2.0 / 0.5**2))


@pytest.mark.parametrize("dx,dy", [(1.0, 1.0), (1.7, 1.7), (1.0, 2.0), (1.5, 0.75), ("map", "map")])
def test_laplacian_splits_agree_at_dx_equal_dy_and_differ_otherwise(dx, dy):
    assert LAPLACIAN_SPLITS == ("separable", "noise-nca")
    s = active_model().seed(3, 1, 10, 12)
    y = torch.arange(10.0)[:, None]
    maps = {"dx": 1.0 + 0.5 * torch.sin(y + torch.arange(12.0)), "dy": 1.2 + 0.3 * torch.cos(y)}  # [10, 12], dx != dy
    spacing = {k: maps[k] if v == "map" else v for k, v in (("dx", dx), ("dy", dy))}
    sep, nn = (NoiseNCA(NCAConfig(laplacian_split=split)).perceive(s, **spacing).view(1, 12, 4, 10, 12) for split in LAPLACIAN_SPLITS)
    assert torch.equal(sep[:, :, :3], nn[:, :, :3])  # id and Sobel features do not depend on the split
    gap = (sep[:, :, 3] - nn[:, :, 3]).abs().max()
    assert gap < 1e-5 if dx == dy != "map" else gap > 0.1


def test_noise_nca_split_is_the_official_one_and_ours_is_blind_across():
    # s = y^2: curvature along y only. Our lap_x sees none of it; the official lap_x a quarter.
    s = torch.zeros(1, 12, 8, 8)
    s[0, 0] = torch.arange(8.0)[:, None] ** 2
    official = torch.tensor([[0.5, 0.0, 0.5], [2.0, -6.0, 2.0], [0.5, 0.0, 0.5]])
    lap = lambda split, dx, dy: NoiseNCA(NCAConfig(laplacian_split=split)).perceive(s, dx=dx, dy=dy)[0, 3, 2:6, 2:6]  # noqa: E731
    assert torch.equal(perception_stencils(2.0, 0.5, "noise-nca")[3], official / 4 + official.T * 4)
    assert torch.allclose(lap("separable", 0.5, 3.0), torch.full((4, 4), 4 * 2.0 / 3.0**2), atol=1e-4)
    assert torch.allclose(lap("noise-nca", 0.5, 3.0), torch.full((4, 4), 2.0 / 0.5**2 + 6.0 / 3.0**2), atol=1e-4)
    with pytest.raises(ValueError, match="laplacian_split"):
        NCAConfig(laplacian_split="official")


@pytest.mark.parametrize("dx,dy", [(1.0, 1.0), (0.5, 2.0)])
def test_fast_field_equals_reference_with_gradients(dx, dy):
    m = active_model().double()
    s = m.seed(2, 2, 9, 11).double().requires_grad_(True)
    ref = m.field_reference(s, dx, dy)
    weight = torch.randn_like(ref)
    g_ref = torch.autograd.grad((ref * weight).sum(), [s, *m.parameters()])
    fast = m.field(s, dx, dy)
    g_fast = torch.autograd.grad((fast * weight).sum(), [s, *m.parameters()])
    assert torch.allclose(fast, ref, atol=1e-12)
    for a, b in zip(g_fast, g_ref):
        assert torch.allclose(a, b, atol=1e-10)


def test_fast_field_gradcheck_small_chunks():
    # Two stacked models (one state each), chunks of 7 rows over 30 cells: chunks must not straddle models.
    from nca_lab.fast_field import fast_field

    ms = [active_model(seed=k).double() for k in range(2)]
    s = ms[0].seed(4, 2, 5, 6).double().requires_grad_(True)
    w1 = torch.stack([m.w1.weight.view(96, 48) for m in ms]).detach().requires_grad_()
    b1 = torch.stack([m.w1.bias for m in ms]).detach().requires_grad_()
    w2 = torch.stack([m.w2.weight.view(12, 96) for m in ms]).detach().requires_grad_()
    stencils = ms[0]._unit_stencils.double()
    assert torch.autograd.gradcheck(lambda s, a, b, c: fast_field(s, stencils, a, b, c, chunk=7), (s, w1, b1, w2))


def test_field_is_translation_equivariant_on_the_torus():
    m = active_model()
    s = m.seed(5, 1, 16, 16)
    with torch.no_grad():
        shifted = m.field(torch.roll(s, (3, -5), (2, 3)))
        assert torch.allclose(shifted, torch.roll(m.field(s), (3, -5), (2, 3)), atol=1e-6)
