"""The models of an evaluation: how each is named in the results, which target image it is
scored against and at what size, and what the evaluation holds of each while it runs."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from .model import NoiseNCA


class TargetSettings(Protocol):
    """Where targets are found (EvalConfig has these)."""

    texture: str | None
    textures_dir: str


def model_label(path: str) -> str:
    """A short name: the model's folder (runs/bubbly-rk4/export/model.json -> bubbly-rk4)."""
    p = Path(path)
    if p.name in ("model.json", "checkpoint.pt"):
        p = p.parent
    if p.name == "export":
        p = p.parent
    return p.stem if p.suffix in (".pt", ".pth") else p.name


def resolve_target(meta: dict, cfg: TargetSettings, model_path: str) -> Path:
    """The target image named in the model's metadata (else cfg.texture), found as given or in cfg.textures_dir."""
    name = meta.get("texture") or cfg.texture
    if not name:
        raise ValueError(f"{model_path}: its metadata names no texture; pass --texture")
    candidate = Path(name)
    return candidate if candidate.is_file() else Path(cfg.textures_dir) / candidate.name


# The target scale of a model whose metadata records no training image_size (imported checkpoints):
# the paper's training size.
DEFAULT_TARGET_SIZE = 128


def target_size(meta: dict) -> int:
    """The side the target is loaded at: the model's training image_size, whatever the grid size.
    A local rule grows patterns of the pixel scale it learned, so a 64 px grid of a 128 px model
    holds a 64 px piece of the 128 px texture; against the target shrunk to 64 px its features would
    be at twice the scale, and the loss would measure the scale, not the texture (the loss compares
    feature distributions, so the two sizes need not agree). nca-quality scores the same way."""
    return int(meta.get("image_size") or DEFAULT_TARGET_SIZE)


@dataclass
class EvalModel:
    """A model loaded for evaluation, with what its results are named and cached by."""

    path: str  # as given in cfg.models
    label: str
    model: NoiseNCA
    meta: dict
    target_path: Path
    partial: Path
    key: dict  # cache_key(...): what the cached results must match
