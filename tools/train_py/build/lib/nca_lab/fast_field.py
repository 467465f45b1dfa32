"""A hand-written forward and backward for the field f(s) = W2 . relu(W1 . perc(s) + b1).

Why: backpropagating through rollouts of 8-32 steps (x 4 stages for RK4) is almost all of the
training time, and autograd's generic path is bound by memory traffic: it writes and re-reads
the [cells x hidden] activations several times per evaluation. Here
- the state lives channels-last, so each cell's 4C perception features are one row and both
  MLP layers are GEMMs on rows;
- the rows are processed in chunks small enough for the hidden activations to stay in cache;
- backward recomputes the hidden activations per chunk (one cheap GEMM) instead of storing
  them, so only the perception rows are kept between forward and backward.
`tests/test_model.py` (test_fast_field_*) checks values and gradients against the plain autograd version.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

CHANNELS_LAST = torch.channels_last
DEFAULT_CHUNK = 4096  # rows per chunk: 4096 x 96 floats = 1.5 MiB of hidden activations


def circular_pad_hw(x: torch.Tensor) -> torch.Tensor:
    """Circular padding by one cell on H and W into a channels-last buffer.

    One pass over the interior plus the four edges (torch.cat twice would copy everything twice).
    Not differentiable by autograd: only used inside _Field, which has its own backward.
    """
    b, c, h, w = x.shape
    out = torch.empty((b, c, h + 2, w + 2), dtype=x.dtype, device=x.device, memory_format=CHANNELS_LAST)
    out[:, :, 1:-1, 1:-1] = x
    out[:, :, 0, 1:-1] = x[:, :, -1]
    out[:, :, -1, 1:-1] = x[:, :, 0]
    out[:, :, :, 0] = out[:, :, :, -2]  # columns last, so the corners wrap too
    out[:, :, :, -1] = out[:, :, :, 1]
    return out


def _hidden(rows: torch.Tensor, w1: torch.Tensor, b1: torch.Tensor) -> torch.Tensor:
    return torch.addmm(b1, rows, w1.t()).relu_()


class _Field(torch.autograd.Function):
    """K models at once: s holds K blocks of B states (model-major), w1/b1/w2 are stacked [K, ...].

    Model k's cells are rows k*n .. (k+1)*n of the channels-last row matrix (n = B*H*W), so
    each model's MLP is its own chunked GEMMs over its own rows; with K = 1 this is exactly
    the single-model computation.
    """

    @staticmethod
    def forward(ctx, s, stencils, w1, b1, w2, chunk):  # type: ignore[override]
        b, c, h, w = s.shape
        k_models = w1.shape[0]
        s = s.contiguous(memory_format=CHANNELS_LAST)
        perc = F.conv2d(circular_pad_hw(s), stencils, groups=c)  # [B, 4C, H, W], channels-last
        rows = perc.permute(0, 2, 3, 1).reshape(-1, perc.shape[1])  # a view: one row per cell
        out = rows.new_empty(rows.shape[0], c)
        for k, lo, hi in _row_chunks(rows.shape[0], k_models, chunk):
            torch.mm(_hidden(rows[lo:hi], w1[k], b1[k]), w2[k].t(), out=out[lo:hi])
        ctx.save_for_backward(rows, stencils, w1, b1, w2)
        ctx.shape, ctx.chunk = (b, c, h, w), chunk
        return out.view(b, h, w, c).permute(0, 3, 1, 2)

    @staticmethod
    def backward(ctx, grad_out):  # type: ignore[override]
        rows, stencils, w1, b1, w2 = ctx.saved_tensors
        (b, c, h, w), chunk = ctx.shape, ctx.chunk
        g = grad_out.permute(0, 2, 3, 1).reshape(-1, c)
        grad_w1, grad_b1, grad_w2 = torch.zeros_like(w1), torch.zeros_like(b1), torch.zeros_like(w2)
        grad_rows = torch.empty_like(rows)
        for k, lo, hi in _row_chunks(rows.shape[0], w1.shape[0], chunk):
            r, gi = rows[lo:hi], g[lo:hi]
            hid = _hidden(r, w1[k], b1[k])  # recomputed: cheaper than storing and re-reading it
            grad_w2[k].addmm_(gi.t(), hid)
            grad_hidden = torch.ops.aten.threshold_backward(gi @ w2[k], hid, 0.0)
            grad_b1[k] += grad_hidden.sum(0)
            grad_w1[k].addmm_(grad_hidden.t(), r)
            torch.mm(grad_hidden, w1[k], out=grad_rows[lo:hi])
        grad_perc = grad_rows.view(b, h, w, -1).permute(0, 3, 1, 2)
        # The adjoint of "circular pad, then cross-correlate" is "circular pad, then
        # cross-correlate with the 180-degree rotated stencils, summed over each channel's filters".
        adjoint = stencils.flip(2, 3).view(c, -1, 3, 3)
        grad_s = F.conv2d(circular_pad_hw(grad_perc), adjoint, groups=c)
        return grad_s, None, grad_w1, grad_b1, grad_w2, None


def _row_chunks(total_rows: int, k_models: int, chunk: int):
    """(model, first row, end row) of each chunk; chunks never straddle two models."""
    if total_rows % k_models:
        raise ValueError(f"{total_rows} cells do not split evenly over {k_models} models")
    per_model = total_rows // k_models
    for k in range(k_models):
        for i in range(0, per_model, chunk):
            yield k, k * per_model + i, k * per_model + min(i + chunk, per_model)


def fast_field(
    s: torch.Tensor, stencils: torch.Tensor, w1: torch.Tensor, b1: torch.Tensor, w2: torch.Tensor, chunk: int = DEFAULT_CHUNK
) -> torch.Tensor:
    """f(s) for s [K*B, C, H, W] (K blocks of B states, one block per model); stencils [4C, 1, 3, 3]
    (grouped); w1 [K, hidden, 4C], b1 [K, hidden], w2 [K, C, hidden] (one model: K = 1).

    Returns a channels-last tensor; keep the state channels-last across steps to avoid copies.
    """
    return _Field.apply(s, stencils, w1, b1, w2, chunk)
