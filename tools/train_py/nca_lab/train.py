"""Training (docs/method.md section 2): a pool of states, random rollouts with the chosen
solver, the VGG texture loss plus overflow, Adam with per-parameter gradient normalisation.

Checkpoints carry the config, the model, the optimiser, the scheduler, the loss history and
every RNG state (checkpoint.pt, small enough to commit), and the pool of states beside it
(pool-<iteration>.pt, 200 MB at paper scale, named by the checkpoint). With both, ``--resume``
continues bit for bit where training stopped; with checkpoint.pt alone (say, on another
machine) it continues from a freshly seeded pool, warns, and records ``exact_resume: false``
in the model's metadata.

The two files are one atomic unit, safe against a kill at any instant: each is written to a
temporary file, flushed and renamed into place; the new pool goes in under a new name first,
then the checkpoint that names it replaces the old checkpoint (the commit point), and only
then is the previous pool deleted. Until that rename the old checkpoint and the pool it names
are untouched; after it the new pair is complete. Leftovers of an interrupted save (temporary
files, a pool no checkpoint names) are removed by the next save or resume.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import random
import re
import sys
import time
import warnings
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from .device import configure_tf32, resolve_device
from .images import load_target
from .loss import LOSS_KINDS, TextureLoss, overflow_loss
from .model import NCAConfig, NoiseNCA, to_rgb
from .safe_load import load_checkpoint
from .tableaux import get_tableau
from .stack import FIELD_IMPLS, ModelStack
from .threads import configure_threads
from .vgg import VGGFeatures, build_vgg16_features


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
    noise_level: float = 0.15  # seed noise amplitude (the seed paper's notebook: 0.15 for every texture)
    seed: int = 0  # seeds every RNG: weights, pool, rollout lengths, loss sampling
    checkpoint_every: int = 100  # iterations between checkpoints
    export: bool = True  # write the browser model folder at the end
    progress: bool = True  # show the tqdm bar
    device: str = "auto"  # auto (CUDA when present), cpu or cuda; may change on --resume
    field_impl: str = "auto"  # the field's implementation: fast (hand-written, CPU), autograd (GPU), auto
    tf32: bool = False  # TF32 tensor cores on CUDA (10-bit mantissa products; see device.py)

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        """A config as a checkpoint saved it. Unknown and missing settings are errors (a default
        standing in for what the run used would be silently wrong), except the execution
        settings of RESUME_FREE, which older checkpoints lack."""
        if not isinstance(d, dict):
            raise ValueError(f"the config is a {type(d).__name__}, not a mapping")
        names = {f.name for f in fields(cls)}
        unknown = sorted(map(str, set(d) - names))
        missing = sorted(names - set(d) - set(RESUME_FREE))
        if unknown or missing:
            raise ValueError("the config " + "; ".join(
                ([f"has unknown settings {', '.join(unknown)}"] if unknown else []) + ([f"lacks {', '.join(missing)}"] if missing else [])
            ))  # fmt: skip
        d = dict(d)
        if not isinstance(d.get("lr_milestones", ()), (list, tuple)):
            raise ValueError(f"the config's lr_milestones is {d['lr_milestones']!r}, not a list")
        d["lr_milestones"] = tuple(d.get("lr_milestones", cls.lr_milestones))
        return cls(**d)


@dataclass
class TrainResult:
    model: NoiseNCA
    losses: list[float] = field(default_factory=list)
    seconds: float = 0.0
    out_dir: Path = Path(".")
    final_loss: float | None = None  # what model.json records: final_loss(texture losses)


# Hard caps on the settings, so that no flag makes a run that cannot finish or fit in memory:
# integer settings in [lo, hi]; a rollout of at most MAX_ROLLOUT_STEPS solver steps (the
# protocol's is 32); a pool of at most MAX_POOL_CELLS cells (pool_size x seed_size^2; the
# paper's 256 x 128^2 is 2^22, about 200 MB at 12 channels).
INT_RANGES = {
    "iterations": (1, 10_000_000),
    "image_size": (16, 4096),  # the target's longer side after resizing; VGG needs 16
    "seed_size": (16, 1024),
    "pool_size": (1, 65_536),
    "batch_size": (1, 4096),
    "reseed_every": (1, 10_000_000),
    "checkpoint_every": (1, 10_000_000),
    "loss_samples": (1, 1 << 20),
    "seed": (0, 2**32 - 1),
}
MAX_ROLLOUT_STEPS = 1024
MAX_POOL_CELLS = 1 << 26
FLOAT_RANGES = {"dt": (0.0, 100.0), "lr": (0.0, 10.0), "lr_gamma": (0.0, 10.0)}  # (lo, hi]


def _check(cfg: TrainConfig) -> None:
    get_tableau(cfg.solver)
    for name, (lo, hi) in INT_RANGES.items():
        v = getattr(cfg, name)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {v!r}")
    for name, (lo, hi) in FLOAT_RANGES.items():
        v = getattr(cfg, name)
        if not (math.isfinite(v) and lo < v <= hi):
            raise ValueError(f"{name} must be a finite number in ({lo:g}, {hi:g}], got {v}")
    if not (math.isfinite(cfg.overflow_weight) and cfg.overflow_weight >= 0):
        raise ValueError(f"overflow_weight must be a finite number >= 0, got {cfg.overflow_weight}")
    if not (math.isfinite(cfg.rollout_max) and 0 < cfg.rollout_min < cfg.rollout_max):
        raise ValueError(f"need 0 < rollout_min < rollout_max, both finite, got {cfg.rollout_min}, {cfg.rollout_max}")
    if round(cfg.rollout_max / cfg.dt) > MAX_ROLLOUT_STEPS:
        raise ValueError(f"rollout_max / dt = {cfg.rollout_max / cfg.dt:g} steps; at most {MAX_ROLLOUT_STEPS} solver steps per rollout")
    if cfg.pool_size * cfg.seed_size**2 > MAX_POOL_CELLS:
        raise ValueError(f"pool_size x seed_size^2 = {cfg.pool_size * cfg.seed_size**2} cells; at most {MAX_POOL_CELLS} (memory)")
    if any(isinstance(m, bool) or not isinstance(m, int) or m < 0 for m in cfg.lr_milestones):
        raise ValueError(f"lr_milestones must be iteration numbers >= 0, got {list(cfg.lr_milestones)}")
    if cfg.batch_size > cfg.pool_size:
        raise ValueError(f"batch_size {cfg.batch_size} exceeds pool_size {cfg.pool_size}")
    if cfg.field_impl not in FIELD_IMPLS:
        raise ValueError(f"unknown field implementation {cfg.field_impl!r}; choose one of {', '.join(FIELD_IMPLS)}")
    if cfg.loss not in LOSS_KINDS:
        raise ValueError(f"unknown loss {cfg.loss!r}; choose one of {', '.join(LOSS_KINDS)}")
    resolve_device(cfg.device)
    NCAConfig(cfg.channels, cfg.hidden, cfg.noise_level)  # inside the model limits, which the browser loader enforces


def checkpoint_path(out_dir: Path) -> Path:
    return out_dir / "checkpoint.pt"


# What a training checkpoint holds ("exact_resume" and "pool" are optional: older ones lack them);
# reading its model (nca-eval, nca-export) needs only the first four.
CHECKPOINT_KEYS = ("config", "model", "texture_losses", "seconds", "iteration", "optimizer", "scheduler", "fresh_seed", "losses", "rng")
MODEL_KEYS = CHECKPOINT_KEYS[:4]


def read_training_checkpoint(state: object, path: Path, keys: tuple[str, ...] = CHECKPOINT_KEYS) -> TrainConfig:
    """The config of a loaded training checkpoint, after checking that it has the entries `keys`
    (all of them for a resume); one-line errors (ValueError) name the file and what is wrong."""
    if not isinstance(state, dict):
        raise ValueError(f"{path} holds a {type(state).__name__}, not an nca-train checkpoint")
    missing = [k for k in keys if k not in state]
    if missing:
        raise ValueError(f"{path} is not a complete nca-train checkpoint: it lacks {', '.join(missing)}")
    for key in ("iteration", "fresh_seed"):
        if key in state and (isinstance(state[key], bool) or not isinstance(state[key], int) or state[key] < 0):
            raise ValueError(f"{path}: {key} must be a non-negative integer, got {state[key]!r}")
    for key in ("losses", "texture_losses"):
        if key in state and not (isinstance(state[key], list) and len(state[key]) == state.get("iteration", len(state[key]))):
            raise ValueError(f"{path}: {key} must be a list of one loss per iteration")
    if isinstance(state["seconds"], bool) or not isinstance(state["seconds"], (int, float)):
        raise ValueError(f"{path}: seconds must be a number, got {state['seconds']!r}")
    try:
        return TrainConfig.from_dict(state["config"])
    except (TypeError, ValueError) as e:
        raise ValueError(f"{path}: {e}") from None


LEGACY_POOL = "pool.pt"  # the pool's name before pools were tagged (checkpoints without a "pool" entry)
_POOL_NAME = re.compile(r"pool(-\d+)?\.pt")  # the pool names a checkpoint may refer to: no paths
_STALE = re.compile(r"(\.(checkpoint\.pt|pool-\d+\.pt)\.\d+\.tmp|checkpoint\.tmp|pool\.tmp)")  # ours, current and old


def pool_name(iteration: int) -> str:
    return f"pool-{iteration:08d}.pt"


def pool_path(out_dir: Path, name: str = LEGACY_POOL) -> Path:
    return out_dir / name


def _test_pause(event: str) -> None:
    """Test hook (tests/test_crash_resume.py): with NCA_LAB_TEST_PAUSE=<event> in the
    environment, say so on stderr at that point and wait there to be SIGKILLed."""
    if os.environ.get("NCA_LAB_TEST_PAUSE") == event:
        print(f"nca-lab-test: paused at {event}", file=sys.stderr, flush=True)
        while True:
            time.sleep(60)


class _PausingFile:
    """A file that calls the test hook after its first write: a save interrupted half way."""

    def __init__(self, f, event: str):
        self.f, self.event, self.written = f, event, False

    def write(self, data) -> int:
        n = self.f.write(data)
        if not self.written:
            self.written = True
            self.f.flush()
            _test_pause(self.event)
        return n

    def flush(self) -> None:
        self.f.flush()


def _atomic_save(obj: dict, path: Path, event: str) -> None:
    """Write `path` whole or not at all: a temporary file, flushed to disk, then renamed."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            torch.save(obj, _PausingFile(f, f"{event}-partial") if "NCA_LAB_TEST_PAUSE" in os.environ else f)
            f.flush()
            os.fsync(f.fileno())
        _test_pause(f"{event}-written")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # an interrupted save keeps the previous file and leaves nothing
        raise
    _test_pause(f"{event}-renamed")


def _remove_leftovers(out_dir: Path, keep_pool: str | None) -> None:
    """Temporary files of interrupted saves, and every pool but the one the checkpoint names."""
    for p in out_dir.iterdir():
        if _STALE.fullmatch(p.name) or (_POOL_NAME.fullmatch(p.name) and p.name != keep_pool):
            p.unlink(missing_ok=True)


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


# Settings that must agree for models to share one batched computation.
SHARED_SETTINGS = ("solver", "dt", "seed_size", "batch_size", "reseed_every", "rollout_min", "rollout_max", "channels", "hidden", "device", "field_impl", "tf32")
# Settings a resumed run may change.
RESUME_FREE = {"iterations": 0, "progress": True, "export": True, "device": "auto", "field_impl": "auto", "tf32": False}


class _Run:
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
            vgg = VGGFeatures().to(device)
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
        if asdict(saved) | free != asdict(cfg) | free:
            changed = sorted(k for k, v in asdict(saved).items() if k not in free and asdict(cfg)[k] != v)
            raise ValueError(
                f"--resume: {ckpt} was written with a different configuration ({', '.join(changed)}); only --iterations and the device settings may change"
            )
        from .checkpoint_import import load_weights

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
        if not isinstance(name, str) or not _POOL_NAME.fullmatch(name):
            raise ValueError(f"--resume: {ckpt} names its pool {name!r}, which is not a pool file name")
        pool = self._saved_pool(pool_path(self.out_dir, name), device)
        if pool is not None:
            self.pool = pool
        else:
            self.pool = self.model.seed(self.fresh_seed % 2**32, cfg.pool_size, cfg.seed_size, cfg.seed_size)
            self.fresh_seed += cfg.pool_size
            self.exact_resume = False
        _remove_leftovers(self.out_dir, name if pool is not None else None)

    def _saved_pool(self, path: Path, device: torch.device) -> torch.Tensor | None:
        """The pool saved with the checkpoint, or None (with a warning) where it cannot be used."""
        cfg = self.cfg
        shape = (cfg.pool_size, cfg.channels, cfg.seed_size, cfg.seed_size)
        why = "is missing"
        if path.exists():
            try:
                saved = load_checkpoint(path, device)
            except ValueError as e:
                saved, why = None, f"is unreadable ({e})"
            if isinstance(saved, dict) and saved.get("iteration") != self.iteration:
                why = "is from another iteration"
            elif isinstance(saved, dict) and isinstance(saved.get("pool"), torch.Tensor) and tuple(saved["pool"].shape) == shape:
                return saved["pool"]
            elif saved is not None:
                why = f"does not hold a pool of shape {list(shape)}"
        warnings.warn(f"--resume: {path} {why}; continuing from a fresh pool (not bit-exact)")
        return None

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
        # The new pool under a new name, then the checkpoint naming it (the commit point), then
        # the old pool goes: a kill at any point leaves one complete checkpoint-and-pool pair.
        name = pool_name(self.iteration)
        _atomic_save({"iteration": self.iteration, "pool": self.pool}, pool_path(self.out_dir, name), f"pool@{self.iteration}")
        _atomic_save(
            {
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
                "pool": name,  # the pool file saved with this checkpoint (not part of it: pools are large)
            },
            self.checkpoint,
            f"checkpoint@{self.iteration}",
        )
        _remove_leftovers(self.out_dir, name)
        _test_pause(f"cleaned@{self.iteration}")

    def finish(self) -> TrainResult:
        cfg = self.cfg
        _test_pause(f"finish@{self.iteration}")
        plot_loss_curve(self.losses, self.texture_losses, self.out_dir / "loss.png", f"{Path(cfg.image).name}, {cfg.solver}, dt={cfg.dt}")
        meta = training_metadata(cfg, self.texture_losses, self.seconds, self.exact_resume)
        summary = {**meta, "seconds_per_iteration": self.seconds / max(len(self.losses), 1)}
        (self.out_dir / "train_summary.json").write_text(json.dumps(summary, indent=2))
        model = self.model.cpu()
        if cfg.export:
            from .model_format import export_model_folder

            export_model_folder(model, self.out_dir / "export", meta, self.target)
        return TrainResult(model, self.losses, self.seconds, self.out_dir, meta["final_loss"])


def _check_batchable(cfgs: list[TrainConfig]) -> None:
    if not cfgs:
        raise ValueError("no models to train")
    for cfg in cfgs:
        _check(cfg)
    for name in SHARED_SETTINGS:
        values = {getattr(c, name) for c in cfgs}
        if len(values) > 1:
            raise ValueError(f"models trained together must share {name}; got {sorted(map(str, values))}")
    dirs = [str(Path(c.out_dir).resolve()) for c in cfgs]
    if len(set(dirs)) < len(dirs):
        raise ValueError("models trained together need distinct out_dir folders")


def train_many(cfgs: list[TrainConfig], resume: bool | list[bool] = False) -> list[TrainResult]:
    """Train K models as one batched computation (one rollout, one VGG pass per iteration for
    all of them); each keeps its own optimiser, schedule, pool, RNG stream, losses and checkpoint.

    Models at different iterations (after a resume) or with different lengths are fine: each
    iteration advances the models that are furthest behind. Every model draws from its own RNG
    stream exactly what a lone nca-train run draws; the rollout length of an iteration is the
    first model's draw, so every model's lengths follow the protocol's distribution, and where
    the lengths agree a model trains as its lone run would. With one model this is nca-train,
    bit for bit.
    """
    _check_batchable(cfgs)
    if any(c.export for c in cfgs):
        # Loaded now, not when the export runs hours later: a run exports with the code it started
        # with, even if the package is edited meanwhile (a half-old, half-new import fails).
        from . import model_format, onnx_field  # noqa: F401
    configure_threads()
    device = resolve_device(cfgs[0].device)
    configure_tf32(cfgs[0].tf32)
    resumes = resume if isinstance(resume, list) else [resume] * len(cfgs)
    runs: list[_Run] = []
    for cfg, res in zip(cfgs, resumes):
        runs.append(_Run(cfg, res, device, runs[0].loss_fn.vgg if runs else None))
    shared = cfgs[0]
    tableau = get_tableau(shared.solver)
    total_iterations = sum(r.cfg.iterations - min(r.iteration, r.cfg.iterations) for r in runs)
    names = ", ".join(f"{Path(r.cfg.image).stem} {r.cfg.solver}" for r in runs[:3]) + (" ..." if len(runs) > 3 else "")
    bar = tqdm(total=total_iterations, disable=not shared.progress, desc=names, unit="model-it")
    while pending := [r for r in runs if not r.done]:
        t0 = time.perf_counter()
        it = min(r.iteration for r in pending)
        active = [r for r in pending if r.iteration == it]
        drawn, durations = [], []
        for run in active:
            with run.rng:  # every model draws what a lone run would; the batch rolls out the first one's length
                drawn.append(run.draw_batch())
                durations.append(shared.rollout_min + (shared.rollout_max - shared.rollout_min) * torch.rand(()).item())
        steps = max(1, round(durations[0] / shared.dt))
        for run in active:
            run.opt.zero_grad(set_to_none=True)
        stack = ModelStack([r.model for r in active], shared.field_impl)
        x = drawn[0][1] if len(drawn) == 1 else torch.cat([xk for _, xk in drawn])
        x, totals, textures = training_step(stack, [r.loss_fn for r in active], x, tableau, shared.dt, steps, shared.overflow_weight, [r.rng for r in active])
        _test_pause(f"step@{it + 1}")  # computed, not yet applied
        bad = [r for r, t in zip(active, totals.tolist()) if not math.isfinite(t)]
        if bad:  # before the update, so the weights and checkpoints stay good
            raise FloatingPointError(
                f"training of {bad[0].out_dir} diverged at iteration {it}: non-finite loss; the last good checkpoint is {bad[0].checkpoint}"
            )
        seconds = (time.perf_counter() - t0) / len(active)  # each model's share of the iteration
        b = shared.batch_size
        for k, (run, (idx, _)) in enumerate(zip(active, drawn)):
            run.record(idx, x[k * b : (k + 1) * b], totals[k].item(), textures[k].item(), seconds)
        bar.update(len(active))
        lead = active[0]
        bar.set_postfix(loss=f"{lead.losses[-1]:.3f}", texture=f"{lead.texture_losses[-1]:.3f}", lr=f"{lead.sched.get_last_lr()[0]:.1e}")
    bar.close()
    return [r.finish() for r in runs]


def train(cfg: TrainConfig, resume: bool = False) -> TrainResult:
    """Train one model (nca-train): train_many with K = 1."""
    return train_many([cfg], resume)[0]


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
