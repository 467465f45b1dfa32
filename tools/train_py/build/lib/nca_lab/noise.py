"""The seeded initial state, specified bit for bit (docs/noise.md).

Only uint32 arithmetic with wrap-around is used so that WGSL, JavaScript and NumPy
produce identical bits. Do not "simplify" this into torch.rand: the browser must be
able to reproduce the exact state a model was evaluated from.
"""

from __future__ import annotations

import numpy as np
import torch

_MUL = np.uint32(747796405)
_INC = np.uint32(2891336453)
_WORD_MUL = np.uint32(277803737)


def pcg_hash(values: np.ndarray | int) -> np.ndarray:
    """PCG-RXS-M-XS hash of uint32 values (Jarzynski & Olano 2020)."""
    v = np.asarray(values, dtype=np.uint64).astype(np.uint32)
    with np.errstate(over="ignore"):
        state = v * _MUL + _INC
        word = ((state >> ((state >> np.uint32(28)) + np.uint32(4))) ^ state) * _WORD_MUL
    return (word >> np.uint32(22)) ^ word


def seeded_state_numpy(seed: int, channels: int, height: int, width: int, noise_level: float) -> np.ndarray:
    """One C x H x W float32 state: (u - 0.5) * noise_level with u from the hash."""
    if seed < 0 or seed >= 2**32:
        raise ValueError(f"seed must be in [0, 2^32), got {seed}")
    c = np.arange(channels, dtype=np.uint64)[:, None, None]
    y = np.arange(height, dtype=np.uint64)[None, :, None]
    x = np.arange(width, dtype=np.uint64)[None, None, :]
    index = ((y * np.uint64(width) + x) * np.uint64(channels) + c) & np.uint64(0xFFFFFFFF)
    seed_hash = pcg_hash(np.uint32(seed)).astype(np.uint64)
    bits = pcg_hash((index + seed_hash) & np.uint64(0xFFFFFFFF))
    u = (bits >> np.uint32(8)).astype(np.float32) * np.float32(2.0**-24)
    return (u - np.float32(0.5)) * np.float32(noise_level)


def seeded_states(seed: int, batch: int, channels: int, height: int, width: int, noise_level: float) -> torch.Tensor:
    """A batch of states with seeds seed, seed + 1, ... as a float32 tensor [B, C, H, W]."""
    states = [seeded_state_numpy((seed + b) % 2**32, channels, height, width, noise_level) for b in range(batch)]
    return torch.from_numpy(np.stack(states))
