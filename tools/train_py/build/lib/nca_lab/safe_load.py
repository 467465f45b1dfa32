"""Reading user-supplied .pt files without running code from them.

A .pt file is a pickle, and unpickling an arbitrary pickle can call any function it names (a
``__reduce__`` payload). So every checkpoint we are handed goes through
``torch.load(weights_only=True)``, whose unpickler rebuilds only tensors, containers and
numbers, plus the few numpy globals our own training checkpoints need (the numpy RNG state
from ``np.random.get_state()``, see checkpoint_format.py). Anything else is refused before it runs, with
an error naming what the file asked for.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import torch
from torch.serialization import get_unsafe_globals_in_checkpoint, safe_globals


class CheckpointError(ValueError):
    """A checkpoint we cannot or will not read (the CLIs print it as one line and exit 2)."""


class UnsafeCheckpointError(CheckpointError):
    """The file names globals outside the allow-list; `refused` lists them ("module.name")."""

    def __init__(self, message: str, refused: list[str]):
        super().__init__(message)
        self.refused = refused


def _numpy_rng_globals() -> list:
    # np.random.get_state() is ("MT19937", uint32 array, ints, float): the array pickles as
    # ndarray + _reconstruct and its dtype as np.dtype, whose BUILD needs the dtype's class.
    multiarray = getattr(np, "_core", None) or np.core  # numpy >= 2 renamed numpy.core
    reconstruct = multiarray.multiarray._reconstruct
    return [
        np.ndarray,
        np.dtype,
        type(np.dtype(np.uint32)),
        reconstruct,
        (reconstruct, "numpy.core.multiarray._reconstruct"),  # the name numpy 1.x writes
    ]


TRAINING_GLOBALS = _numpy_rng_globals()


def map_device(device: str | torch.device) -> torch.device:
    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError) as e:
        raise CheckpointError(f"bad device {device!r}: {e}") from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise CheckpointError(f"device {device!r} requested but CUDA is not available here")
    return dev


def _refused_globals(path: Path) -> list[str]:
    # A static scan of the pickle (nothing runs): the globals the weights-only loader refused.
    try:
        with safe_globals(TRAINING_GLOBALS):
            return sorted(get_unsafe_globals_in_checkpoint(path))
    except Exception:  # not a zip checkpoint: the caller reports torch's own message instead
        return []


def _weights_only_reason(e: Exception) -> str:
    # torch wraps the unpickler's one-line reason in paragraphs of advice; keep the reason.
    text = str(e)
    reason = text.split("WeightsUnpickler error:", 1)[-1].split("Check the documentation", 1)[0]
    return " ".join(reason.split()) or text.strip().splitlines()[0]


def load_checkpoint(path: str | Path, device: str | torch.device = "cpu"):
    """The object saved in `path`, tensors moved to `device` (files saved on CUDA load anywhere).

    Raises UnsafeCheckpointError for a file that needs globals outside the allow-list (a pickled
    module or a code payload), CheckpointError for anything unreadable.
    """
    p = Path(path)
    dev = map_device(device)
    try:
        with safe_globals(TRAINING_GLOBALS):
            return torch.load(p, map_location=dev, weights_only=True)
    except pickle.UnpicklingError as e:
        refused = _refused_globals(p)
        if not refused:  # refused for something other than a global: a corrupt or foreign file
            raise CheckpointError(f"{p} is not a readable PyTorch checkpoint: {_weights_only_reason(e)}") from None
        raise UnsafeCheckpointError(
            f"{p} refers to {', '.join(refused)}, which a checkpoint may not load (unpickling it could run code from the file); "
            f"accepted: state dicts, nca-train checkpoints, Noise-NCA whole-module files",
            refused,
        ) from None
    except Exception as e:  # torch raises many types for a corrupt file; all mean "unreadable"
        raise CheckpointError(f"{p} is not a readable PyTorch checkpoint: {e}") from None


__all__ = ["CheckpointError", "TRAINING_GLOBALS", "UnsafeCheckpointError", "load_checkpoint", "map_device"]
