"""Two models blended in their field: ds/dt = (1 - a) f1(s) + a f2(s), with the amount a a scalar or
a per-cell map in [0, 1] (docs/method.md, "Blending two models"). The browser engines blend the same
way; this is the reference their golden fixture (tests/fixtures/golden-blend/) is written from."""

from __future__ import annotations

import torch

from .model import NoiseNCA, Spacing
from .solvers import rk_step
from .tableaux import Tableau

# What the amount may be: a number, or a tensor broadcastable to [B, 1, H, W].
Amount = float | torch.Tensor


def check_blend_pair(first: NoiseNCA, second: NoiseNCA) -> None:
    """Both fields act on the same state, so they must agree on its channels (hidden width and
    Laplacian split may differ: each model perceives with its own)."""
    a, b = first.config.channels, second.config.channels
    if a != b:
        raise ValueError(f"blending needs two models of the same channel count, got {a} and {b}")


def check_amount(amount: Amount) -> Amount:
    """a in [0, 1], finite: outside it the blend extrapolates past either model, which neither was trained for."""
    values = torch.as_tensor(amount, dtype=torch.float64)
    if not bool(torch.isfinite(values).all()) or bool((values < 0).any()) or bool((values > 1).any()):
        raise ValueError("the blend amount must lie in [0, 1]")
    return amount


def blended_field(first: NoiseNCA, second: NoiseNCA, amount: Amount, s: torch.Tensor, dx: Spacing = 1.0, dy: Spacing = 1.0) -> torch.Tensor:
    """(1 - a) f1(s) + a f2(s), each model's field at the same spacings."""
    return (1 - amount) * first.field(s, dx, dy) + amount * second.field(s, dx, dy)


def blended_rollout(
    first: NoiseNCA, second: NoiseNCA, amount: Amount, s: torch.Tensor, tableau: Tableau, dt: float, steps: int, *, dx: Spacing = 1.0, dy: Spacing = 1.0
) -> torch.Tensor:
    """`steps` steps of `tableau` on the blended field (every stage evaluates both models)."""
    check_blend_pair(first, second)
    check_amount(amount)
    for _ in range(steps):
        s = rk_step(lambda _t, y: blended_field(first, second, amount, y, dx, dy), s, 0.0, dt, tableau)
    return s
