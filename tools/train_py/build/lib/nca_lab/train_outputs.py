"""What a finished training run leaves beside its checkpoint: the model's training metadata,
train_summary.json, the loss curve (loss.png) and, unless disabled, the exported model folder."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from .atomic_file import save_figure, write_atomic
from .model import NoiseNCA
from .model_format import export_model_folder
from .train_config import TrainConfig


def write_training_outputs(
    cfg: TrainConfig, model: NoiseNCA, losses: list[float], texture_losses: list[float], seconds: float, exact_resume: bool, target: torch.Tensor
) -> dict:
    """Write the outputs of a finished run into cfg.out_dir; returns the model's metadata."""
    out_dir = Path(cfg.out_dir)
    plot_loss_curve(losses, texture_losses, out_dir / "loss.png", f"{Path(cfg.image).name}, {cfg.solver}, dt={cfg.dt}")
    meta = training_metadata(cfg, texture_losses, seconds, exact_resume)
    summary = {**meta, "seconds_per_iteration": seconds / max(len(losses), 1)}
    write_atomic(out_dir / "train_summary.json", json.dumps(summary, indent=2))
    if cfg.export:
        export_model_folder(model, out_dir / "export", meta, target)
    return meta


def final_loss(losses: list[float], window: int = 50) -> float | None:
    """Mean of the last `window` iterations' texture losses (one iteration's loss is noisy, and
    the overflow term's spikes say little about the texture)."""
    return float(np.mean(losses[-window:])) if losses else None


def training_metadata(cfg: TrainConfig, texture_losses: list[float], seconds: float, exact_resume: bool = True) -> dict:
    return {
        "exact_resume": exact_resume,
        "source": "nca-train",
        "texture": Path(cfg.image).name,
        "solver": cfg.solver,
        "dt": cfg.dt,
        "iterations": len(texture_losses),
        "final_loss": final_loss(texture_losses),
        "image_size": cfg.image_size,
        "seed": cfg.seed,
        "seconds": round(seconds, 2),
        "loss": cfg.loss,
    }


def plot_loss_curve(losses: list[float], texture_losses: list[float], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(losses, lw=0.6, alpha=0.4, label="total (texture + overflow)")
    ax.plot(texture_losses, lw=0.8, alpha=0.7, label="texture")
    if len(texture_losses) >= 20:
        k = max(len(texture_losses) // 50, 5)
        smooth = np.convolve(texture_losses, np.ones(k) / k, mode="valid")
        ax.plot(np.arange(k - 1, len(texture_losses)), smooth, lw=1.5, label=f"texture, mean of {k}")
    ax.set_yscale("log")
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    plt.close(fig)
