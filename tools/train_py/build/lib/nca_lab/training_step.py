"""One training iteration's computation for K models at once: the rollout, the texture loss from
one shared VGG pass, the backward pass and the per-parameter gradient normalisation; and the
per-model RNG streams that keep K models batched identical to K lone runs."""

from __future__ import annotations

import contextlib

import torch

from .loss import TextureLoss, overflow_loss
from .model import NoiseNCA, to_rgb
from .stack import ModelStack


def _normalise_gradients(model: NoiseNCA) -> None:
    # Each parameter's gradient divided by its own norm (Noise-NCA): steps of fixed size per tensor.
    for p in model.parameters():
        if p.grad is not None:
            p.grad /= p.grad.norm() + 1e-8


class RngStream:
    """One model's stream of the global torch RNG, swapped in around that model's draws.

    K models trained in one process then each draw what K separate runs would (with K = 1 the
    swap changes nothing). Every draw is on the CPU generator, whatever the device.
    """

    def __init__(self, state: torch.Tensor):
        self.state = state

    def __enter__(self) -> "RngStream":
        self._outer = torch.get_rng_state()
        torch.set_rng_state(self.state)
        return self

    def __exit__(self, *exc) -> None:
        self.state = torch.get_rng_state()
        torch.set_rng_state(self._outer)


def training_step(
    stack: ModelStack, loss_fns: list[TextureLoss], x: torch.Tensor, tableau, dt: float, steps: int, overflow_weight: float, rngs: list[RngStream] | None = None
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Roll out the K models' batches (x: [K*B, ...], model-major), score each against its own
    target from one shared VGG pass, backpropagate all, normalise each model's gradients.

    Returns (final states, total losses [K], texture losses [K]); the total adds the overflow term.
    """
    x = stack.rollout(x, tableau, dt, steps)
    b = x.shape[0] // len(stack)
    feats = loss_fns[0].vgg(to_rgb(x))
    totals, textures = [], []
    for k, loss_fn in enumerate(loss_fns):
        part = slice(k * b, (k + 1) * b)
        with rngs[k] if rngs else contextlib.nullcontext():  # the loss samples features at random
            texture = loss_fn.score([f[part] for f in feats]).mean()
        totals.append(texture + overflow_weight * overflow_loss(x[part]))
        textures.append(texture.detach())
    total = torch.stack(totals)
    total.sum().backward()
    for model in stack.models:
        _normalise_gradients(model)
    return x, total.detach(), torch.stack(textures)
