"""Training (docs/method.md section 2): K models as one batched computation, each with a pool
of states, random rollouts with the chosen solver, the VGG texture loss plus overflow, and Adam
with per-parameter gradient normalisation. One model is K = 1 (nca-train).

The pieces: train_config.py (the settings), training_run.py (one model's state, its resume and
checkpoints), checkpoint_format.py (the files, and why a kill at any instant is survivable),
training_step.py (one iteration's computation), train_outputs.py (what a finished run leaves).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import torch
from tqdm import tqdm

from .device import configure_tf32, resolve_device
from .run_events import events
from .stack import ModelStack
from .tableaux import get_tableau
from .threads import configure_threads
from .train_config import SHARED_SETTINGS, TrainConfig, check_config
from .training_run import ModelRun, TrainResult
from .training_step import training_step

__all__ = ["TrainConfig", "TrainResult", "train", "train_many"]


def _check_batchable(cfgs: list[TrainConfig]) -> None:
    if not cfgs:
        raise ValueError("no models to train")
    for cfg in cfgs:
        check_config(cfg)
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
        from . import onnx_field  # noqa: F401
    configure_threads()
    device = resolve_device(cfgs[0].device)
    configure_tf32(cfgs[0].tf32)
    resumes = resume if isinstance(resume, list) else [resume] * len(cfgs)
    runs: list[ModelRun] = []
    for cfg, res in zip(cfgs, resumes):
        runs.append(ModelRun(cfg, res, device, runs[0].loss_fn.vgg if runs else None))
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
        events().reached(f"step@{it + 1}")  # computed, not yet applied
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
