"""Training (../shared/DESIGN.md section 2): a pool of states, random rollouts with the chosen
solver, the VGG texture loss plus overflow, Adam with per-parameter gradient normalisation.

Checkpoints carry the config, the model, the optimiser, the scheduler, the loss history and
every RNG state (checkpoint.pt, small enough to commit), and the pool of states beside it
(pool.pt, 200 MB at paper scale). With both, ``--resume`` continues bit for bit where training
stopped; with checkpoint.pt alone (say, on another machine) it continues from a freshly seeded
pool, warns, and records ``exact_resume: false`` in the model's metadata.
"""

from __future__ import annotations

import json
import random
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from .images import load_target
from .loss import TextureLoss, overflow_loss
from .model import NCAConfig, NoiseNCA, to_rgb
from .safe_load import load_checkpoint
from .solvers import get_tableau
from .threads import configure_threads


@dataclass
class TrainConfig:
    image: str = ""  # path of the target texture (any RGB image)
    out_dir: str = "runs/model"  # checkpoints, loss curve and the exported model go here
    solver: str = "euler"  # training solver: a tableau name (euler, heun, rk4, ...)
    dt: float = 1.0  # training step size
    iterations: int = 3000  # optimiser steps
    image_size: int = 128  # target resized so its longer side is at most this
    seed_size: int = 128  # side of the training states
    pool_size: int = 256  # states kept between iterations
    batch_size: int = 4  # states per iteration
    reseed_every: int = 20  # every N iterations one batch slot is replaced by a fresh seed
    rollout_min: float = 8.0  # rollout length in time units, drawn uniformly in [min, max)
    rollout_max: float = 32.0  # (steps = round(time / dt); at dt = 1 this is the paper's 8..32 steps)
    lr: float = 1e-3  # Adam learning rate
    lr_milestones: tuple[int, ...] = (1000, 2000)  # MultiStepLR milestones
    lr_gamma: float = 0.3  # MultiStepLR factor
    loss: str = "ot"  # texture loss: ot (relaxed optimal transport), gram, sw (sliced Wasserstein)
    loss_samples: int = 1024  # feature vectors sampled per VGG layer
    overflow_weight: float = 1.0  # weight of sum |s - clamp(s, -1, 1)|
    channels: int = 12  # NCA state channels
    hidden: int = 96  # NCA hidden width
    noise_level: float = 1.0  # seed noise amplitude
    seed: int = 0  # seeds every RNG: weights, pool, rollout lengths, loss sampling
    checkpoint_every: int = 100  # iterations between checkpoints
    export: bool = True  # write the browser model folder at the end
    progress: bool = True  # show the tqdm bar

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        d = dict(d)
        d["lr_milestones"] = tuple(d.get("lr_milestones", cls.lr_milestones))
        return cls(**d)


@dataclass
class TrainResult:
    model: NoiseNCA
    losses: list[float] = field(default_factory=list)
    seconds: float = 0.0
    out_dir: Path = Path(".")


def _check(cfg: TrainConfig) -> None:
    get_tableau(cfg.solver)
    if not cfg.dt > 0:
        raise ValueError(f"dt must be positive, got {cfg.dt}")
    if not 0 < cfg.rollout_min < cfg.rollout_max:
        raise ValueError(f"need 0 < rollout_min < rollout_max, got {cfg.rollout_min}, {cfg.rollout_max}")
    if cfg.batch_size > cfg.pool_size:
        raise ValueError(f"batch_size {cfg.batch_size} exceeds pool_size {cfg.pool_size}")
    for name in ("iterations", "seed_size", "pool_size", "batch_size", "reseed_every", "checkpoint_every", "channels", "hidden"):
        if getattr(cfg, name) < 1:
            raise ValueError(f"{name} must be at least 1, got {getattr(cfg, name)}")


def checkpoint_path(out_dir: Path) -> Path:
    return out_dir / "checkpoint.pt"


def pool_path(out_dir: Path) -> Path:
    return out_dir / "pool.pt"


def _atomic_save(obj: dict, path: Path) -> None:
    tmp = path.with_suffix(".tmp")
    torch.save(obj, tmp)
    tmp.replace(path)  # an interrupted save keeps the previous file


def _rng_state() -> dict:
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}


def _set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])


def _normalise_gradients(model: NoiseNCA) -> None:
    # Each parameter's gradient divided by its own norm (Noise-NCA): steps of fixed size per tensor.
    for p in model.parameters():
        if p.grad is not None:
            p.grad /= p.grad.norm() + 1e-8


def training_step(model: NoiseNCA, loss_fn: TextureLoss, x: torch.Tensor, tableau, dt: float, steps: int, overflow_weight: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Roll out, score, backpropagate and normalise the gradients.

    Returns (final states, total loss, texture loss); the total adds the overflow term.
    """
    x = model.rollout(x, tableau, dt, steps)
    texture = loss_fn(to_rgb(x)).mean()
    loss = texture + overflow_weight * overflow_loss(x)
    loss.backward()
    _normalise_gradients(model)
    return x, loss, texture.detach()


def train(cfg: TrainConfig, resume: bool = False) -> TrainResult:
    _check(cfg)
    configure_threads()
    out_dir = Path(cfg.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = load_target(cfg.image, cfg.image_size)
    tableau = get_tableau(cfg.solver)

    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    random.seed(cfg.seed)
    model = NoiseNCA(NCAConfig(cfg.channels, cfg.hidden, cfg.noise_level))
    loss_fn = TextureLoss(target, cfg.loss, cfg.loss_samples)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    sched = torch.optim.lr_scheduler.MultiStepLR(opt, list(cfg.lr_milestones), cfg.lr_gamma)
    pool = model.seed(cfg.seed * 1_000_003, cfg.pool_size, cfg.seed_size, cfg.seed_size)
    fresh_seed = cfg.seed * 1_000_003 + cfg.pool_size  # fresh seeds continue the counter
    losses: list[float] = []  # total loss per iteration
    texture_losses: list[float] = []  # its texture part (without the overflow term)
    start_it, seconds = 0, 0.0
    exact_resume = True

    ckpt = checkpoint_path(out_dir)
    if resume:
        if not ckpt.exists():
            raise FileNotFoundError(f"--resume: no checkpoint at {ckpt}")
        state = load_checkpoint(ckpt)  # weights only: a checkpoint's code never runs
        saved = TrainConfig.from_dict(state["config"])
        free = {"iterations": 0, "progress": True, "export": True}  # what a resumed run may change
        if asdict(saved) | free != asdict(cfg) | free:
            raise ValueError(f"--resume: {ckpt} was written with a different configuration; only --iterations may change")
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        fresh_seed, losses, texture_losses = state["fresh_seed"], state["losses"], state["texture_losses"]
        start_it, seconds = state["iteration"], state["seconds"]
        exact_resume = state.get("exact_resume", True)  # stays false once a resume was inexact
        _set_rng_state(state["rng"])
        saved_pool = torch.load(pool_path(out_dir), weights_only=True) if pool_path(out_dir).exists() else None
        if saved_pool is not None and saved_pool["iteration"] == start_it:
            pool = saved_pool["pool"]
        else:
            warnings.warn(f"--resume: {pool_path(out_dir)} is missing or from another iteration; continuing from a fresh pool (not bit-exact)")
            pool = model.seed(fresh_seed % 2**32, cfg.pool_size, cfg.seed_size, cfg.seed_size)
            fresh_seed += cfg.pool_size
            exact_resume = False

    def save_checkpoint(iteration: int) -> None:
        # The pool first: a crash between the two saves leaves a pool tagged with a newer
        # iteration than the checkpoint, which resume detects.
        _atomic_save({"iteration": iteration, "pool": pool}, pool_path(out_dir))
        _atomic_save(
            {
                "config": asdict(cfg),
                "iteration": iteration,
                "model": model.state_dict(),
                "optimizer": opt.state_dict(),
                "scheduler": sched.state_dict(),
                "fresh_seed": fresh_seed,
                "exact_resume": exact_resume,
                "losses": losses,
                "texture_losses": texture_losses,
                "seconds": seconds,
                "rng": _rng_state(),
            },
            ckpt,
        )

    bar = tqdm(range(start_it, cfg.iterations), initial=start_it, total=cfg.iterations, disable=not cfg.progress, desc=f"{Path(cfg.image).stem} {cfg.solver}")
    for it in bar:
        t0 = time.perf_counter()
        idx = torch.randperm(cfg.pool_size)[: cfg.batch_size]
        x = pool[idx]
        if it % cfg.reseed_every == 0:
            x[:1] = model.seed(fresh_seed % 2**32, 1, cfg.seed_size, cfg.seed_size)
            fresh_seed += 1
        duration = cfg.rollout_min + (cfg.rollout_max - cfg.rollout_min) * torch.rand(()).item()
        steps = max(1, round(duration / cfg.dt))
        opt.zero_grad(set_to_none=True)
        x, loss, texture = training_step(model, loss_fn, x, tableau, cfg.dt, steps, cfg.overflow_weight)
        if not torch.isfinite(loss):  # before the update, so the weights and checkpoint stay good
            raise FloatingPointError(f"training diverged at iteration {it}: loss {loss.item()}; the last good checkpoint is {ckpt}")
        opt.step()
        sched.step()
        pool[idx] = x.detach()
        losses.append(loss.item())
        texture_losses.append(texture.item())
        seconds += time.perf_counter() - t0
        bar.set_postfix(loss=f"{losses[-1]:.3f}", texture=f"{texture_losses[-1]:.3f}", lr=f"{sched.get_last_lr()[0]:.1e}")
        if (it + 1) % cfg.checkpoint_every == 0 or it + 1 == cfg.iterations:
            save_checkpoint(it + 1)
    bar.close()

    plot_loss_curve(losses, texture_losses, out_dir / "loss.png", f"{Path(cfg.image).name}, {cfg.solver}, dt={cfg.dt}")
    meta = training_metadata(cfg, texture_losses, seconds, exact_resume)
    (out_dir / "train_summary.json").write_text(json.dumps({**meta, "seconds_per_iteration": seconds / max(len(losses), 1)}, indent=2))
    result = TrainResult(model, losses, seconds, out_dir)
    if cfg.export:
        from .model_format import export_model_folder

        export_model_folder(model, out_dir / "export", meta, target)
    return result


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
    fig.savefig(path, dpi=100)
    plt.close(fig)
