"""Where the computation runs: `--device auto|cpu|cuda` and the TF32 switch, in one place.

auto is CUDA when PyTorch sees a GPU, else the CPU. Every RNG draw of training and evaluation
stays on the CPU (pool indices, rollout lengths, the loss's feature sampling, the seeded
states, which are hashed in NumPy), so a CUDA run consumes exactly the random numbers of the
CPU run with the same seed and differs from it by floating-point rounding only.

TF32: on Ampere and later GPUs, matrix products and convolutions can run on tensor cores with
a 10-bit mantissa (about 1e-3 relative error per product instead of 1e-7). PyTorch keeps it
off for matmul but on for cuDNN convolutions by default, so the published Noise-NCA models
(1x1 convolutions) were most likely trained with TF32. We keep fp32 everywhere unless --tf32
is given, which turns it on for both.
"""

from __future__ import annotations

import torch

DEVICES = ("auto", "cpu", "cuda")


def resolve_device(name: str) -> torch.device:
    """The torch.device for auto|cpu|cuda (or cuda:N); a clear error when CUDA is asked for but absent."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cpu":
        return torch.device("cpu")
    if name == "cuda" or name.startswith("cuda:"):
        if not torch.cuda.is_available():
            raise ValueError(f"--device {name}: PyTorch sees no CUDA device here (torch {torch.__version__}); use --device cpu or auto")
        return torch.device(name)
    raise ValueError(f"unknown device {name!r}; choose one of {', '.join(DEVICES)} (or cuda:N)")


def configure_tf32(enabled: bool) -> None:
    """TF32 tensor cores for matmul and cuDNN convolutions, on or off (no effect on the CPU)."""
    torch.backends.cuda.matmul.allow_tf32 = enabled
    torch.backends.cudnn.allow_tf32 = enabled
