"""The evaluation's runners: one (test solver, dt) point for K models at once, cfg.runs runs of
each, batched: fixed-step solvers (run_points) and adaptive ones (run_points_adaptive), with the
divergence criterion of eval_config.py and the final-window score.

Adaptive test solvers (bs3, dopri5: solvers.EMBEDDED_PAIRS) approximate the exact flow of the
learned PDE to a tolerance (rtol, atol) instead of taking a fixed dt; the protocol's dt axis does
not apply to them (one point per solver, rows with dt = None). Everything else is as for the
fixed-step solvers: the same horizon in time units, the loss sampled at the same times (every
run lands exactly on each sample time and on the horizon), the same divergence criterion,
checked after every accepted step. Each row also records the steps accepted and rejected and the
median, smallest and largest accepted dt (run_points_adaptive).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from .eval_config import MAX_STEPS, EvalConfig, controller, sample_times
from .loss import TextureLoss
from .model import NoiseNCA, to_display_rgb, to_rgb
from .solvers import AdaptiveIntegrator, StepSizeTooSmall
from .stack import ModelStack
from .tableaux import get_pair, get_tableau, is_adaptive


@dataclass
class PointResult:
    scores: list[float]  # per run, NaN where diverged
    diverged_time: list[float | None]  # per run, time of divergence
    max_abs: list[float]  # per run, largest |s| seen
    final_rgb: torch.Tensor  # [3, H, W] of run 0 at the end
    steps: list[dict] | None = None  # adaptive solvers, per run: accepted, rejected, dt_median, dt_min, dt_max


@torch.no_grad()
def run_points(stack: ModelStack, loss_fns: list[TextureLoss], solver: str, dt: float | None, cfg: EvalConfig) -> list[PointResult]:
    """One (test solver, dt) point for K models at once: cfg.runs runs of each, one batched
    rollout ([K*runs, C, H, W], model-major), each model scored against its own target with its
    own generator, so every model's result is the one it gets evaluated alone. A model whose
    runs have all diverged leaves the batch (alone, its rollout would stop there).
    An adaptive solver (dt ignored) goes to run_points_adaptive."""
    if is_adaptive(solver):
        return run_points_adaptive(stack, loss_fns, solver, cfg)
    tableau = get_tableau(solver)
    k_models, runs = len(stack), cfg.runs
    steps = max(1, round(cfg.horizon / dt))
    window_start = max(0, round((cfg.horizon - cfg.window) / dt))
    sample_every = max(1, round(cfg.loss_every / dt))
    x = torch.cat([m.seed(cfg.seed, runs, cfg.size, cfg.size) for m in stack.models]).contiguous(memory_format=torch.channels_last)
    dev = x.device
    # Bookkeeping per run of every model ([K, runs]); x holds the runs of the models in `active`.
    alive = torch.ones(k_models, runs, dtype=torch.bool, device=dev)
    diverged_step = torch.zeros(k_models, runs, dtype=torch.long, device=dev)  # 0 while alive
    max_abs = torch.zeros(k_models, runs, device=dev)
    totals, counts = torch.zeros(k_models, runs, device=dev), 0
    rgb: list[torch.Tensor | None] = [None] * k_models  # run 0's final picture, once known
    active = list(range(k_models))
    gens = [torch.Generator().manual_seed(cfg.seed) for _ in range(k_models)]  # the loss's feature sampling, reproducible
    for step in range(1, steps + 1):
        x = stack.step(x, tableau, dt)
        peak = x.abs().amax(dim=(1, 2, 3)).view(len(active), runs)
        bad = alive[active] & ~(peak <= cfg.divergence_bound)  # ~(<=) also catches NaN
        diverged_step[active] = torch.where(bad, step, diverged_step[active])
        alive[active] &= ~bad
        # Park diverged runs at zero so inf/NaN arithmetic does not slow the batch.
        x = torch.where(bad.view(-1, 1, 1, 1), 0.0, x)
        max_abs[active] = torch.where(alive[active], torch.maximum(max_abs[active], peak), max_abs[active])
        if step > window_start and (step - window_start) % sample_every == 0:
            totals[active] += _scores(x, alive[active], [loss_fns[k] for k in active], [gens[k] for k in active], runs)
            counts += 1
        keep = alive[active].any(dim=1).tolist()
        if not all(keep):
            for k, kept, first in zip(active, keep, x[::runs]):
                if not kept:
                    rgb[k] = to_display_rgb(first[None])[0].cpu()
            active = [k for k, kept in zip(active, keep) if kept]
            if not active:
                break
            x = x.view(len(keep), runs, *x.shape[1:])[torch.tensor(keep, device=dev)].flatten(0, 1).contiguous(memory_format=torch.channels_last)
            stack = ModelStack([stack.models[i] for i, kept in enumerate(keep) if kept], stack.field_impl)
    if counts == 0 and active:  # a horizon shorter than one sample interval: score the final state
        totals[active] = _scores(x, alive[active], [loss_fns[k] for k in active], [gens[k] for k in active], runs)
        counts = 1
    for k, first in zip(active, x[::runs]):
        rgb[k] = to_display_rgb(first[None])[0].cpu()
    scores = torch.where(alive, totals / max(counts, 1), torch.full_like(totals, float("nan"))).cpu()
    times = [[s * dt if s > 0 else None for s in row] for row in diverged_step.tolist()]
    peaks = max_abs.cpu().tolist()
    return [PointResult(scores[k].tolist(), times[k], peaks[k], rgb[k].contiguous()) for k in range(k_models)]


@torch.no_grad()
def run_points_adaptive(stack: ModelStack, loss_fns: list[TextureLoss], solver: str, cfg: EvalConfig) -> list[PointResult]:
    """An adaptive test solver's point for K models at once, cfg.runs runs each.

    Batching: one step size per step for a whole grid (solvers.error_norm) means one dt per
    model-run. The K x runs states still lie in one batch, but each model-run is its own group of
    the AdaptiveIntegrator, with its own time, dt, error norm and step counts, and each step
    evaluates the field of only the groups that move, as a stack with one entry per model-run
    (ModelStack of the runs' models), so a group's trajectory never depends on the others and a
    model-run costs the same field evaluations batched or alone. Why not each point unbatched:
    the batch keeps the one-VGG-pass scoring and the GPU's occupancy of the fixed-step path.
    Every group lands exactly on each loss sample time; the loss is sampled when all groups are
    there, for every model at once with its own generator, as in run_points. So the results
    equal the one-model-at-a-time evaluation (tests/test_adaptive.py checks it).
    A run diverges (checked after every accepted step) as under the fixed-step solvers; it then
    stops, parked at zero. A run whose step size would fall below cfg.dt_min is an error.
    """
    pair, ctrl = get_pair(solver), controller(cfg)
    k_models, runs = len(stack), cfg.runs
    x = torch.cat([m.seed(cfg.seed, runs, cfg.size, cfg.size) for m in stack.models]).contiguous(memory_format=torch.channels_last)
    dev = x.device
    per_group = [m for m in stack.models for _ in range(runs)]

    def field_for(groups: list[int]):
        sub = ModelStack([per_group[g] for g in groups], stack.field_impl)
        return lambda _t, y: sub.field(y)

    try:
        integ = AdaptiveIntegrator(field_for, x, pair, ctrl)
        n = len(per_group)
        alive = torch.ones(n, dtype=torch.bool)
        diverged_time: list[float | None] = [None] * n
        max_abs = torch.zeros(n, dtype=torch.float64)
        totals, counts = torch.zeros(k_models, runs, device=dev), 0
        gens = [torch.Generator().manual_seed(cfg.seed) for _ in range(k_models)]
        samples = sample_times(cfg)
        for t_stop in samples if samples and samples[-1] == cfg.horizon else [*samples, cfg.horizon]:
            while (att := integ.attempt(t_stop)) is not None:
                acc = att.groups[att.accepted]
                if len(acc):
                    peak = integ.y[acc.to(dev)].abs().amax(dim=(1, 2, 3)).double().cpu()
                    bad = ~(peak <= cfg.divergence_bound)  # ~(<=) also catches NaN
                    for g in acc[bad].tolist():
                        diverged_time[g] = float(integ.t[g])
                    if bad.any():
                        gone = acc[bad]
                        alive[gone] = False
                        integ.active[gone] = False
                        integ.y[gone.to(dev)] = 0.0  # parked, as in run_points, so no inf/NaN reaches the loss
                    ok = acc[~bad]
                    max_abs[ok] = torch.maximum(max_abs[ok], peak[~bad])
                if ((integ.accepted + integ.rejected > MAX_STEPS) & integ.active).any():
                    raise ValueError(f"{solver}: more than {MAX_STEPS} steps in one run; loosen --rtol/--atol or raise --dt-min")
            if t_stop in samples or not samples:
                totals += _scores(integ.y, alive.view(k_models, runs).to(dev), loss_fns, gens, runs)
                counts += 1
    except StepSizeTooSmall as e:
        raise StepSizeTooSmall(f"model {e.group // runs} of the batch, run {e.group % runs}: {e}", e.group, e.t) from None
    alive_km = alive.view(k_models, runs).to(dev)
    scores = torch.where(alive_km, totals / max(counts, 1), torch.full_like(totals, float("nan"))).cpu()
    out = []
    for k in range(k_models):
        groups = range(k * runs, (k + 1) * runs)
        out.append(PointResult(
            scores[k].tolist(), [diverged_time[g] for g in groups], [float(max_abs[g]) for g in groups],
            to_display_rgb(integ.y[k * runs : k * runs + 1])[0].cpu().contiguous(), [integ.dt_stats(g) for g in groups],
        ))  # fmt: skip
    return out


def _scores(x: torch.Tensor, alive: torch.Tensor, loss_fns: list[TextureLoss], gens: list[torch.Generator], runs: int) -> torch.Tensor:
    """[models, runs]: every run's loss against its model's target, from one VGG pass over the
    models that still have a live run (a model whose runs all diverged is not scored, as it is
    not when alone)."""
    out = torch.zeros(len(loss_fns), runs, device=x.device)
    live = alive.any(dim=1).nonzero().flatten().tolist()
    if not live:
        return out
    states = x if len(live) == len(loss_fns) else x.view(-1, runs, *x.shape[1:])[live].flatten(0, 1)
    feats = loss_fns[0].vgg(to_rgb(states))
    for i, k in enumerate(live):
        part = slice(i * runs, (i + 1) * runs)
        out[k] = loss_fns[k].score([f[part] for f in feats], gens[k])
    return out


def run_point(model: NoiseNCA, loss_fn: TextureLoss, solver: str, dt: float, cfg: EvalConfig) -> PointResult:
    """One (model, test solver, dt) point: cfg.runs runs batched."""
    return run_points(ModelStack([model], cfg.field_impl), [loss_fn], solver, dt, cfg)[0]
