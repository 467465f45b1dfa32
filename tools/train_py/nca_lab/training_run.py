"""One model's training: its config, weights, optimiser, schedule, pool, RNG stream and losses,
started afresh or resumed from its checkpoint (checkpoint_format.py), saved every
checkpoint_every iterations and finished with its outputs (train_outputs.py).

With checkpoint.pt and its pool, a resume continues bit for bit where training stopped; with
checkpoint.pt alone (say, on another machine) it continues from a freshly seeded pool, warns,
and records ``exact_resume: false`` in the model's metadata.
"""

from __future__ import annotations

import random
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from .checkpoint_format import LEGACY_POOL, checkpoint_path, is_pool_name, pool_path, read_pool, read_training_checkpoint, remove_leftovers, save_checkpoint
from .checkpoint_import import load_weights
from .images import load_target
from .loss import TextureLoss
from .model import NCAConfig, NoiseNCA
from .run_events import events
from .safe_load import load_checkpoint
from .train_config import RESUME_FREE, TrainConfig, settings_changed
from .train_outputs import write_training_outputs
from .training_step import RngStream
from .vgg import VGGFeatures, build_vgg16_features


@dataclass
class TrainResult:
    model: NoiseNCA
    losses: list[float] = field(default_factory=list)
    seconds: float = 0.0
    out_dir: Path = Path(".")
    final_loss: float | None = None  # what model.json records: final_loss(texture losses)



class ModelRun:
    """One model's training: its config, weights, optimiser, schedule, pool, RNG stream, losses."""

    def __init__(self, cfg: TrainConfig, resume: bool, device: torch.device, vgg: VGGFeatures | None):
        self.cfg = cfg
        self.out_dir = Path(cfg.out_dir)
        self.target = load_target(cfg.image, cfg.image_size)  # a bad image is refused before anything is written
        self.out_dir.mkdir(parents=True, exist_ok=True)
        torch.manual_seed(cfg.seed)
        np.random.seed(cfg.seed)
        random.seed(cfg.seed)
        self.model = NoiseNCA(NCAConfig(cfg.channels, cfg.hidden, cfg.noise_level))
        if vgg is None:
            vgg = VGGFeatures.from_source(cfg.vgg_source).to(device)
        else:
            build_vgg16_features()  # draws what building VGGFeatures draws: this model's stream is a lone run's
        self.model.to(device)
        self.loss_fn = TextureLoss(self.target.to(device), cfg.loss, cfg.loss_samples, vgg=vgg)
        self.opt = torch.optim.Adam(self.model.parameters(), lr=cfg.lr)
        self.sched = torch.optim.lr_scheduler.MultiStepLR(self.opt, list(cfg.lr_milestones), cfg.lr_gamma)
        self.pool = self.model.seed(cfg.seed * 1_000_003, cfg.pool_size, cfg.seed_size, cfg.seed_size)
        self.fresh_seed = cfg.seed * 1_000_003 + cfg.pool_size  # fresh seeds continue the counter
        self.losses: list[float] = []  # total loss per iteration
        self.texture_losses: list[float] = []  # its texture part (without the overflow term)
        self.iteration, self.seconds, self.exact_resume = 0, 0.0, True
        self.rng = RngStream(torch.get_rng_state())
        self.numpy_rng, self.python_rng = np.random.get_state(), random.getstate()
        if resume:
            self._resume(device)

    @property
    def checkpoint(self) -> Path:
        return checkpoint_path(self.out_dir)

    def _resume(self, device: torch.device) -> None:
        cfg, ckpt = self.cfg, self.checkpoint
        if not ckpt.exists():
            raise FileNotFoundError(f"--resume: no checkpoint at {ckpt}")
        state = load_checkpoint(ckpt, device)  # weights only: a checkpoint's code never runs
        saved = read_training_checkpoint(state, ckpt)
        free = RESUME_FREE | {"out_dir": ""}  # a run folder may be moved or copied, and resumed there
        if changed := settings_changed(asdict(saved), asdict(cfg), free):
            raise ValueError(
                f"--resume: {ckpt} was written with a different configuration ({', '.join(changed)}); only --iterations and the device settings may change"
            )
        load_weights(self.model, state["model"], ckpt)
        try:
            self.opt.load_state_dict(state["optimizer"])
            self.sched.load_state_dict(state["scheduler"])
            self.rng.state = state["rng"]["torch"]
            self.numpy_rng, self.python_rng = state["rng"]["numpy"], state["rng"]["python"]
            torch.Generator().set_state(self.rng.state)  # each state tried on a throwaway generator
            np.random.RandomState().set_state(self.numpy_rng)
            random.Random().setstate(self.python_rng)
        except (KeyError, TypeError, ValueError, RuntimeError, IndexError) as e:
            raise ValueError(f"--resume: {ckpt} is damaged (optimizer, scheduler or RNG state): {type(e).__name__}: {e}") from None
        self.fresh_seed, self.losses, self.texture_losses = state["fresh_seed"], state["losses"], state["texture_losses"]
        self.iteration, self.seconds = state["iteration"], state["seconds"]
        self.exact_resume = state.get("exact_resume", True)  # stays false once a resume was inexact
        name = state.get("pool", LEGACY_POOL)
        if not is_pool_name(name):
            raise ValueError(f"--resume: {ckpt} names its pool {name!r}, which is not a pool file name")
        shape = (cfg.pool_size, cfg.channels, cfg.seed_size, cfg.seed_size)
        pool = read_pool(pool_path(self.out_dir, name), self.iteration, shape, device)
        if pool is not None:
            self.pool = pool
        else:
            self.pool = self.model.seed(self.fresh_seed % 2**32, cfg.pool_size, cfg.seed_size, cfg.seed_size)
            self.fresh_seed += cfg.pool_size
            self.exact_resume = False
        remove_leftovers(self.out_dir, name if pool is not None else None)

    @property
    def done(self) -> bool:
        return self.iteration >= self.cfg.iterations

    def draw_batch(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(pool indices, states) for this iteration; call inside self.rng."""
        cfg = self.cfg
        idx = torch.randperm(cfg.pool_size)[: cfg.batch_size]
        x = self.pool[idx]
        if self.iteration % cfg.reseed_every == 0:
            x[:1] = self.model.seed(self.fresh_seed % 2**32, 1, cfg.seed_size, cfg.seed_size)
            self.fresh_seed += 1
        return idx, x

    def record(self, idx: torch.Tensor, x: torch.Tensor, loss: float, texture: float, seconds: float) -> None:
        """After the backward pass: the optimiser step, the pool update and the checkpoint."""
        self.opt.step()
        self.sched.step()
        self.pool[idx] = x.detach()
        self.losses.append(loss)
        self.texture_losses.append(texture)
        self.seconds += seconds
        self.iteration += 1
        if self.iteration % self.cfg.checkpoint_every == 0 or self.done:
            self.save_checkpoint()

    def save_checkpoint(self) -> None:
        state = {
            "config": asdict(self.cfg),
            "iteration": self.iteration,
            "model": self.model.state_dict(),
            "optimizer": self.opt.state_dict(),
            "scheduler": self.sched.state_dict(),
            "fresh_seed": self.fresh_seed,
            "exact_resume": self.exact_resume,
            "losses": self.losses,
            "texture_losses": self.texture_losses,
            "seconds": self.seconds,
            "rng": {"torch": self.rng.state, "numpy": self.numpy_rng, "python": self.python_rng},
        }
        try:
            save_checkpoint(self.out_dir, self.iteration, self.pool, state)
        except OSError as e:
            raise OSError(e.errno, f"{e.strerror} (saving iteration {self.iteration}; {self._intact()})", e.filename) from None

    def _intact(self) -> str:
        """What a failed save left: the pair it did not replace."""
        try:
            saved = load_checkpoint(checkpoint_path(self.out_dir))["iteration"]
        except (OSError, ValueError, KeyError, TypeError):
            return "no checkpoint was written before it"
        return f"the checkpoint of iteration {saved} is intact: nca-train --resume continues from it once there is room"

    def finish(self) -> TrainResult:
        events().reached(f"finish@{self.iteration}")
        model = self.model.cpu()
        meta = write_training_outputs(self.cfg, model, self.losses, self.texture_losses, self.seconds, self.exact_resume, self.target)
        return TrainResult(model, self.losses, self.seconds, self.out_dir, meta["final_loss"])
