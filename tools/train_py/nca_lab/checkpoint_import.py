"""Loading models from any of the files people have: our model folders / model.json, our training
checkpoints, and Noise-NCA PyTorch checkpoints (state dicts with w1.weight, w1.bias, w2.weight,
as the official Noise-NCA code saves them)."""

from __future__ import annotations

from pathlib import Path

import torch

from .model import FEATURES_PER_CHANNEL, NCAConfig, NoiseNCA
from .model_format import ModelFormatError, load_model_file

REQUIRED_KEYS = ("w1.weight", "w1.bias", "w2.weight")


class CheckpointError(ValueError):
    pass


def model_from_state_dict(state: dict, noise_level: float) -> NoiseNCA:
    """A NoiseNCA from a Noise-NCA state dict; channels and hidden size are read off the shapes."""
    missing = [k for k in REQUIRED_KEYS if k not in state]
    if missing:
        raise CheckpointError(f"checkpoint lacks {', '.join(missing)} (has {', '.join(sorted(state)[:8])})")
    w1, b1, w2 = (torch.as_tensor(state[k]).float() for k in REQUIRED_KEYS)
    if w1.dim() == 2:  # accept Linear-shaped weights too
        w1 = w1[:, :, None, None]
    if w2.dim() == 2:
        w2 = w2[:, :, None, None]
    hidden, features = w1.shape[:2]
    channels = w2.shape[0]
    if w1.shape[2:] != (1, 1) or w2.shape[2:] != (1, 1):
        raise CheckpointError(f"w1.weight and w2.weight must be 1x1 convolutions, got {tuple(w1.shape)} and {tuple(w2.shape)}")
    if features != FEATURES_PER_CHANNEL * channels or w2.shape[1] != hidden or b1.shape != (hidden,):
        raise CheckpointError(
            f"inconsistent shapes: w1.weight {tuple(w1.shape)}, w1.bias {tuple(b1.shape)}, w2.weight {tuple(w2.shape)}; "
            f"expected [hidden, 4*channels], [hidden], [channels, hidden]"
        )
    if not all(torch.isfinite(t).all() for t in (w1, b1, w2)):
        raise CheckpointError("checkpoint weights contain non-finite values")
    model = NoiseNCA(NCAConfig(channels, hidden, noise_level))
    model.load_state_dict({"w1.weight": w1, "w1.bias": b1, "w2.weight": w2})
    return model


def load_any_model(path: str | Path, noise_level: float | None = None) -> tuple[NoiseNCA, dict]:
    """(model, training metadata) from a model folder, model.json, our checkpoint.pt or a Noise-NCA .pt/.pth."""
    p = Path(path)
    if p.is_dir() or p.suffix == ".json":
        return load_model_file(p)
    if not p.is_file():
        raise CheckpointError(f"model path {p} does not exist")
    try:
        raw = torch.load(p, map_location="cpu", weights_only=False)
    except Exception as e:  # torch raises many types for a corrupt file; all mean "unreadable"
        raise CheckpointError(f"{p} is not a readable PyTorch checkpoint: {e}") from None
    if isinstance(raw, dict) and "config" in raw and "model" in raw:  # our training checkpoint
        from .train import TrainConfig, training_metadata

        cfg = TrainConfig.from_dict(raw["config"])
        model = NoiseNCA(NCAConfig(cfg.channels, cfg.hidden, cfg.noise_level))
        model.load_state_dict(raw["model"])
        return model, training_metadata(cfg, raw["texture_losses"], raw["seconds"], raw.get("exact_resume", True))
    if isinstance(raw, torch.nn.Module):
        raw = raw.state_dict()
    if isinstance(raw, dict) and "state_dict" in raw and isinstance(raw["state_dict"], dict):
        raw = raw["state_dict"]
    if not isinstance(raw, dict):
        raise CheckpointError(f"{p} holds a {type(raw).__name__}, not a state dict")
    if noise_level is None:
        raise CheckpointError(f"{p} is a Noise-NCA checkpoint, which does not record its noise level: pass --noise-level")
    model = model_from_state_dict(raw, noise_level)
    meta = {"source": "import", "texture": None, "solver": "euler", "dt": 1.0, "iterations": None, "final_loss": None, "checkpoint": p.name}
    return model, meta


__all__ = ["CheckpointError", "ModelFormatError", "load_any_model", "model_from_state_dict"]
