"""K models advanced as one computation: the study trains and evaluates many models per process.

The states of K models lie in one batch, model-major ([K*B, C, H, W]: model k owns rows
k*B .. (k+1)*B), so one perception convolution, one stacked MLP and one VGG pass serve all of
them, while every model keeps its own weights (and, in training, its own optimiser, pool and
loss record). The models' parameters are stacked on every call, so gradients flow back to each
model's own tensors. With K = 1 every operation is the single-model one, bit for bit.

Two implementations of the stacked field:
- "fast": the hand-written forward/backward of fast_field.py (cache-sized GEMM chunks), the
  fastest on the CPU;
- "autograd": perception convolution plus batched matrix products, differentiated by autograd;
  one large kernel per layer, the natural choice on a GPU.
"auto" takes fast on the CPU and autograd on CUDA.
"""

from __future__ import annotations

from typing import Sequence

import torch
import torch.nn.functional as F

from .fast_field import fast_field
from .model import NoiseNCA
from .solvers import rk_step
from .tableaux import Tableau

FIELD_IMPLS = ("auto", "fast", "autograd")


def autograd_field(s: torch.Tensor, stencils: torch.Tensor, w1: torch.Tensor, b1: torch.Tensor, w2: torch.Tensor) -> torch.Tensor:
    """The stacked field by autograd: same arguments and result as fast_field."""
    k_models, hidden, features = w1.shape
    b, c, h, w = s.shape
    perc = F.conv2d(F.pad(s, (1, 1, 1, 1), mode="circular"), stencils, groups=c)
    rows = perc.permute(0, 2, 3, 1).reshape(k_models, -1, features)  # [K, B/K*H*W, 4C]
    hid = torch.baddbmm(b1.unsqueeze(1), rows, w1.transpose(1, 2)).relu()
    out = torch.bmm(hid, w2.transpose(1, 2))  # [K, cells, C]
    return out.view(b, h, w, c).permute(0, 3, 1, 2)


class ModelStack:
    """A list of NoiseNCA models of one shape (channels, hidden) run as one batch."""

    def __init__(self, models: Sequence[NoiseNCA], field_impl: str = "auto"):
        if not models:
            raise ValueError("a model stack needs at least one model")
        shapes = {(m.config.channels, m.config.hidden) for m in models}
        if len(shapes) > 1:
            raise ValueError(f"models of different shapes (channels, hidden) cannot share a batch: {sorted(shapes)}")
        if field_impl not in FIELD_IMPLS:
            raise ValueError(f"unknown field implementation {field_impl!r}; choose one of {', '.join(FIELD_IMPLS)}")
        self.models = list(models)
        self.channels, self.hidden = shapes.pop()
        device = self.models[0].w1.weight.device
        self.field_impl = ("autograd" if device.type == "cuda" else "fast") if field_impl == "auto" else field_impl

    def __len__(self) -> int:
        return len(self.models)

    def stacked_weights(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        c, h = self.channels, self.hidden
        w1 = torch.stack([m.w1.weight.view(h, 4 * c) for m in self.models])
        b1 = torch.stack([m.w1.bias for m in self.models])
        w2 = torch.stack([m.w2.weight.view(c, h) for m in self.models])
        return w1, b1, w2

    def field(self, s: torch.Tensor) -> torch.Tensor:
        """ds/dt for s [K*B, C, H, W] at unit spacing (training and evaluation use dx = dy = 1)."""
        stencils = self.models[0]._unit_stencils
        if self.field_impl == "fast":
            return fast_field(s, stencils, *self.stacked_weights())
        return autograd_field(s, stencils, *self.stacked_weights())

    def step(self, s: torch.Tensor, tableau: Tableau, dt: float) -> torch.Tensor:
        return rk_step(lambda _t, y: self.field(y), s, 0.0, dt, tableau)

    def rollout(self, s: torch.Tensor, tableau: Tableau, dt: float, steps: int) -> torch.Tensor:
        s = s.contiguous(memory_format=torch.channels_last)  # the layout fast_field keeps
        for _ in range(steps):
            s = self.step(s, tableau, dt)
        return s


__all__ = ["FIELD_IMPLS", "ModelStack", "autograd_field"]
