"""Texture losses on VGG16 features: relaxed optimal transport (default), Gram, sliced Wasserstein,
plus the overflow term that keeps the state inside [-1, 1].

Feature scale: the Caffe VGG16 sees 0..255 inputs, so its activations are ~50-100x larger than
torchvision's. Cosine distances ignore scale but the moment and Gram terms do not, so each
layer's features are divided by a constant measured once on the target (the root mean square of
its activations). Then target-vs-itself is ~0 and noise-vs-target is O(1), as the authors report.
"""

from __future__ import annotations

from typing import Literal

import torch
import torch.nn.functional as F

from .vgg import VGGFeatures

LossKind = Literal["ot", "gram", "sw"]
LOSS_KINDS: tuple[str, ...] = ("ot", "gram", "sw")


def _flat(feat: torch.Tensor) -> torch.Tensor:
    """[B, C, H, W] -> [B, H*W, C]."""
    return feat.flatten(2).transpose(1, 2)


def _sample(x: torch.Tensor, n: int, generator: torch.Generator | None) -> torch.Tensor:
    """n feature vectors drawn without replacement (all of them when there are fewer)."""
    count = x.shape[1]
    if count <= n:
        return x
    idx = torch.randperm(count, generator=generator, device="cpu")[:n].to(x.device)
    return x[:, idx]


def _cov(x: torch.Tensor, mean: torch.Tensor) -> torch.Tensor:
    xc = x - mean
    return xc.transpose(1, 2) @ xc / max(x.shape[1] - 1, 1)


def relaxed_ot(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Kolkin et al. (2019) relaxed EMD on cosine distances plus a mean/covariance moment term.

    x: [B, N, C] sampled features of the images, y: [1, M, C] of the target; returns [B].
    """
    cost = 1.0 - F.normalize(x, dim=2) @ F.normalize(y, dim=2).transpose(1, 2)  # [B, N, M]
    remd = torch.maximum(cost.min(dim=2).values.mean(1), cost.min(dim=1).values.mean(1))
    mx, my = x.mean(1, keepdim=True), y.mean(1, keepdim=True)
    moment = (mx - my).abs().mean((1, 2)) + (_cov(x, mx) - _cov(y, my)).abs().mean((1, 2))
    return remd + moment


def gram(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    gx = x.transpose(1, 2) @ x / x.shape[1]
    gy = y.transpose(1, 2) @ y / y.shape[1]
    return (gx - gy).pow(2).mean((1, 2))


def sliced_wasserstein(x: torch.Tensor, y: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
    """Squared distance between sorted 1-D projections on C random directions (equal sample counts)."""
    dirs = F.normalize(torch.randn(x.shape[2], x.shape[2], generator=generator, device="cpu").to(x), dim=0)
    n = min(x.shape[1], y.shape[1])
    px = (x[:, :n] @ dirs).sort(dim=1).values
    py = (y[:, :n] @ dirs).sort(dim=1).values
    return (px - py).pow(2).mean((1, 2))


class TextureLoss(torch.nn.Module):
    """Loss of a batch of RGB images (in [0, 1], [B, 3, H, W]) against one target; returns [B]."""

    def __init__(self, target_rgb: torch.Tensor, kind: str = "ot", samples: int = 1024, vgg: VGGFeatures | None = None):
        super().__init__()
        if kind not in LOSS_KINDS:
            raise ValueError(f"unknown loss {kind!r}; choose one of {', '.join(LOSS_KINDS)}")
        self.kind, self.samples = kind, samples
        self.vgg = vgg or VGGFeatures()
        with torch.no_grad():
            feats = self.vgg(target_rgb)
            self.scales = [f.pow(2).mean().sqrt().clamp_min(1e-6).item() for f in feats]
            self.target = [_flat(f) / s for f, s in zip(feats, self.scales)]

    def forward(self, rgb: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        return self.score(self.vgg(rgb), generator)

    def score(self, feats: list[torch.Tensor], generator: torch.Generator | None = None) -> torch.Tensor:
        """The loss from VGG features already computed (one VGG pass can serve several models'
        losses, each against its own target: see stack.py); returns [B]."""
        total = feats[0].new_zeros(feats[0].shape[0])
        for feat, scale, target in zip(feats, self.scales, self.target):
            x = _sample(_flat(feat) / scale, self.samples, generator)
            y = _sample(target, self.samples, generator)
            if self.kind == "ot":
                total = total + relaxed_ot(x, y)
            elif self.kind == "gram":
                total = total + gram(x, y)
            else:
                total = total + sliced_wasserstein(x, y, generator)
        return total


def overflow_loss(s: torch.Tensor) -> torch.Tensor:
    """sum |s - clamp(s, -1, 1)|: zero while every value stays in [-1, 1]."""
    return (s - s.clamp(-1.0, 1.0)).abs().sum()
