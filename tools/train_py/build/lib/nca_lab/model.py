"""The Noise-NCA of docs/method.md section 1: perception filters, a two-layer MLP field
f(s), and one solver step s -> s + dt * (tableau combination of f evaluations).

Parameter names (w1.weight, w1.bias, w2.weight as 1x1 convolutions) follow the official
Noise-NCA code so its checkpoints load as they are.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F
from torch import nn

from .fast_field import fast_field
from .noise import seeded_states
from .solvers import rk_step
from .tableaux import Tableau

FILTER_NAMES = ("identity", "sobel_x", "sobel_y", "laplacian")
FEATURES_PER_CHANNEL = len(FILTER_NAMES)

_SOBEL_X = torch.tensor([[-1.0, 0.0, 1.0], [-2.0, 0.0, 2.0], [-1.0, 0.0, 1.0]])
_IDENTITY = torch.tensor([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
# lap_x of each Laplacian split (lap_y = lap_x.T); both sum to [[1,2,1],[2,-12,2],[1,2,1]], so
# they differ only at dx != dy (docs/model-format.md, "Laplacian splits").
_LAP_X = {
    # [.5, 3, .5]^T (x) [1, -2, 1]: a second difference along x only, blind to curvature along y.
    "separable": torch.tensor([[0.5, -1.0, 0.5], [3.0, -6.0, 3.0], [0.5, -1.0, 0.5]]),
    # The official Noise-NCA code's: its lap_x also sees y curvature; kept for imported models.
    "noise-nca": torch.tensor([[0.5, 0.0, 0.5], [2.0, -6.0, 2.0], [0.5, 0.0, 0.5]]),
}
LAPLACIAN_SPLITS = tuple(_LAP_X)


def raw_stencils(split: str = "separable") -> torch.Tensor:
    """The five raw stencils (id, sobel_x, sobel_y, lap_x, lap_y); with spacings they combine into
    the four features (id, sx / dx, sy / dy, lap_x / dx^2 + lap_y / dy^2)."""
    lap_x = _LAP_X[split]
    return torch.stack([_IDENTITY, _SOBEL_X, _SOBEL_X.T, lap_x, lap_x.T])


Spacing = float | torch.Tensor  # a scalar, or a per-pixel map broadcastable to [B, 1, H, W]
# The perception angle in radians (docs/method.md, "Rotation and alignment of the perception"):
# a scalar, or a per-pixel map broadcastable to [B, 1, H, W] (alignment.perception_angles builds one).
Angle = float | torch.Tensor

# The browser loader's limits on a model (src/model/model.ts MODEL_LIMITS and its noise_level check;
# tests/test_constants.py compares the two). Every model built here lies inside them, so no
# exporter can write a model the loader refuses, and no bad seed noise reaches a rollout.
MODEL_LIMITS = {
    "channels": (3, 64),  # inclusive; channels 0..2 are RGB
    "hidden": (1, 1024),  # inclusive
    "noise_level": (0.0, 100.0),  # (lo, hi]: positive, finite, at most 100
}


def check_noise_level(value: float, name: str = "noise_level") -> float:
    lo, hi = MODEL_LIMITS["noise_level"]
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (math.isfinite(value) and lo < value <= hi):
        raise ValueError(f"{name} must be a finite number in ({lo:g}, {hi:g}], got {value!r}")
    return float(value)


def check_size(value: int, name: str) -> int:
    lo, hi = MODEL_LIMITS[name]
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not lo <= value <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return value


@dataclass
class NCAConfig:
    channels: int = 12  # state channels per cell; 0..2 are RGB
    hidden: int = 96  # width of the MLP's hidden layer
    noise_level: float = 1.0  # seed s0 = (U[0,1) - 0.5) * noise_level
    laplacian_split: str = "separable"  # lap_x / lap_y pair used at dx != dy, one of LAPLACIAN_SPLITS

    def __post_init__(self) -> None:
        check_size(self.channels, "channels")
        check_size(self.hidden, "hidden")
        check_noise_level(self.noise_level)
        if self.laplacian_split not in _LAP_X:
            raise ValueError(f"laplacian_split must be one of {LAPLACIAN_SPLITS}, got {self.laplacian_split!r}")

    def to_dict(self) -> dict:
        return asdict(self)


def perception_stencils(dx: float = 1.0, dy: float = 1.0, split: str = "separable", angle: float = 0.0) -> torch.Tensor:
    """The four 3x3 stencils [id, sobel_x/dx, sobel_y/dy, laplacian] for scalar spacings (float32);
    at a non-zero angle the two Sobel stencils are rotated (rotated_stencils)."""
    if angle != 0.0:
        return rotated_stencils(dx, dy, angle, split).float()
    id_, sx, sy, lx, ly = raw_stencils(split)
    return torch.stack([id_, sx / dx, sy / dy, lx / dx**2 + ly / dy**2])


def rotated_stencils(dx: float, dy: float, angle: float, split: str = "separable") -> torch.Tensor:
    """The four stencils at a scalar angle, in float64: the rotated features are linear in the raw
    Sobel results, so sx' = (c/dx) SX - (s/dy) SY and sy' = (s/dx) SX + (c/dy) SY are stencils too,
    and a rotated field keeps the fast path. float64 so a double model is not rounded to float32."""
    id_, sx, sy, lx, ly = raw_stencils(split).double()
    c, s = math.cos(angle), math.sin(angle)
    return torch.stack([id_, sx * (c / dx) - sy * (s / dy), sx * (s / dx) + sy * (c / dy), lx / dx**2 + ly / dy**2])


def circular_pad(x: torch.Tensor) -> torch.Tensor:
    return F.pad(x, (1, 1, 1, 1), mode="circular")


class NoiseNCA(nn.Module):
    def __init__(self, config: NCAConfig | None = None):
        super().__init__()
        self.config = config or NCAConfig()
        c, h = self.config.channels, self.config.hidden
        self.w1 = nn.Conv2d(c * FEATURES_PER_CHANNEL, h, 1)
        self.w2 = nn.Conv2d(h, c, 1, bias=False)
        nn.init.xavier_normal_(self.w1.weight, gain=0.2)
        nn.init.zeros_(self.w1.bias)
        nn.init.zeros_(self.w2.weight)  # start from the identity dynamics ds/dt = 0
        self.register_buffer("_unit_stencils", self._grouped(self._stencils()), persistent=False)

    def _stencils(self, dx: float = 1.0, dy: float = 1.0, angle: float = 0.0) -> torch.Tensor:
        # angle 0 keeps the float32 stencils of before the angle existed: bit-identical results.
        if angle == 0.0:
            return perception_stencils(dx, dy, self.config.laplacian_split)
        return rotated_stencils(dx, dy, angle, self.config.laplacian_split)

    def _scalar_weight(self, s: torch.Tensor, dx: float, dy: float, angle: float) -> torch.Tensor:
        """The grouped stencils for scalar spacings and angle (the cached unit ones when they apply)."""
        if dx == 1.0 and dy == 1.0 and angle == 0.0:
            return self._unit_stencils
        return self._grouped(self._stencils(dx, dy, angle)).to(s)

    def _grouped(self, stencils: torch.Tensor) -> torch.Tensor:
        # One grouped convolution does all channels at once: output 4c+f = filter f on channel c.
        return stencils.repeat(self.config.channels, 1, 1).unsqueeze(1)

    def perceive(self, s: torch.Tensor, dx: Spacing = 1.0, dy: Spacing = 1.0, angle: Angle = 0.0) -> torch.Tensor:
        """Perception features [B, 4C, H, W] in channel-major order (4c + f). At a non-zero angle the
        Sobel pair is read in a frame turned by it, after the spacing (docs/method.md):
        sx' = cos * gx - sin * gy, sy' = sin * gx + cos * gy."""
        c = self.config.channels
        padded = circular_pad(s)
        if not any(torch.is_tensor(v) for v in (dx, dy, angle)):
            return F.conv2d(padded, self._scalar_weight(s, dx, dy, angle), groups=c)
        # Per-pixel spacings or angle: the raw stencils, then scale, rotate and combine per pixel.
        b, _, h, w = s.shape
        raw = F.conv2d(padded, raw_stencils(self.config.laplacian_split).to(s).repeat(c, 1, 1).unsqueeze(1), groups=c).view(b, c, 5, h, w)
        inv_dx = 1.0 / torch.as_tensor(dx, dtype=s.dtype).expand(b, 1, h, w)
        inv_dy = 1.0 / torch.as_tensor(dy, dtype=s.dtype).expand(b, 1, h, w)
        gx, gy = raw[:, :, 1] * inv_dx, raw[:, :, 2] * inv_dy
        if torch.is_tensor(angle) or angle != 0.0:  # angle 0 leaves gx, gy as they are (bit-identical)
            if torch.is_tensor(angle):
                angle = torch.as_tensor(angle, dtype=s.dtype, device=s.device).expand(b, 1, h, w)
                cos, sin = torch.cos(angle), torch.sin(angle)
            else:
                cos, sin = math.cos(angle), math.sin(angle)
            gx, gy = cos * gx - sin * gy, sin * gx + cos * gy
        feats = torch.stack([raw[:, :, 0], gx, gy, raw[:, :, 3] * inv_dx**2 + raw[:, :, 4] * inv_dy**2], dim=2)
        return feats.reshape(b, c * FEATURES_PER_CHANNEL, h, w)

    def field(self, s: torch.Tensor, dx: Spacing = 1.0, dy: Spacing = 1.0, angle: Angle = 0.0) -> torch.Tensor:
        """ds/dt = W2 . relu(W1 . perc(s) + b1); the fast path for scalar spacings and angle (see fast_field)."""
        if any(torch.is_tensor(v) for v in (dx, dy, angle)):
            return self.field_reference(s, dx, dy, angle)
        c, h = self.config.channels, self.config.hidden
        stencils = self._scalar_weight(s, dx, dy, angle)
        return fast_field(s, stencils, self.w1.weight.view(1, h, 4 * c), self.w1.bias.view(1, h), self.w2.weight.view(1, c, h))

    def field_reference(self, s: torch.Tensor, dx: Spacing = 1.0, dy: Spacing = 1.0, angle: Angle = 0.0) -> torch.Tensor:
        """The same field through plain autograd modules: the readable definition, and the baseline."""
        return self.w2(torch.relu(self.w1(self.perceive(s, dx, dy, angle))))

    def step(self, s: torch.Tensor, tableau: Tableau, dt: float, dx: Spacing = 1.0, dy: Spacing = 1.0, angle: Angle = 0.0) -> torch.Tensor:
        return rk_step(lambda _t, y: self.field(y, dx, dy, angle), s, 0.0, dt, tableau)

    def rollout(
        self, s: torch.Tensor, tableau: Tableau, dt: float, steps: int, *, dx: Spacing = 1.0, dy: Spacing = 1.0, angle: Angle = 0.0
    ) -> torch.Tensor:
        s = s.contiguous(memory_format=torch.channels_last)  # the layout fast_field keeps
        for _ in range(steps):
            s = self.step(s, tableau, dt, dx, dy, angle)
        return s

    def seed(self, seed: int, batch: int, height: int, width: int) -> torch.Tensor:
        cfg = self.config
        return seeded_states(seed, batch, cfg.channels, height, width, cfg.noise_level).to(self.w1.weight.device)

    def forward(self, s: torch.Tensor, tableau: Tableau, dt: float = 1.0) -> torch.Tensor:
        return self.step(s, tableau, dt)


def check_finite_weights(model: NoiseNCA, where: str) -> None:
    """Refuse a model with NaN or infinite weights: its rollouts would be reported as divergence."""
    bad = [name for name, t in model.state_dict().items() if not torch.isfinite(t).all()]
    if bad:
        raise ValueError(f"{where}: non-finite weights (NaN or inf) in {', '.join(bad)}; this is a broken model, not a diverging one")


def to_rgb(s: torch.Tensor) -> torch.Tensor:
    """The RGB image of a state, unclamped: what the loss sees (the overflow term keeps it in range)."""
    return s[:, :3] + 0.5


def to_display_rgb(s: torch.Tensor) -> torch.Tensor:
    """RGB clamped to [0, 1], for pictures only."""
    return to_rgb(s).clamp(0.0, 1.0)
