"""What an evaluation is told: EvalConfig, the caps and checks on its settings, its points
(test solver x dt) and the times the loss is sampled at.

Divergence criterion. A run is *diverged* as soon as its state holds a non-finite value or any
|s| > divergence_bound (default 10). Why 10: the overflow term trains every value into
[-1, 1] and converged models stay there (see the `max_abs` column), while an unstable
discretisation grows geometrically once it leaves that range, so a bound 10x the trained range
separates the two with a wide margin and catches a blow-up long before float32 overflows.
A diverged run has no score (NaN) and `diverged = true`; it is never reported as a large loss.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

from .device import resolve_device
from .eval_models import model_label
from .model import check_noise_level
from .solvers import Controller
from .stack import FIELD_IMPLS
from .tableaux import check_test_solver, is_adaptive

DEFAULT_DIVERGENCE_BOUND = 10.0
# Hard caps, so that no flag makes an evaluation that cannot finish or fit in memory: at most
# MAX_STEPS solver steps per point (horizon / dt; the paper's longest is 1000 / 0.1 = 10^4), grids
# of at most MAX_SIZE^2 cells, at most MAX_RUNS runs.
MAX_STEPS = 1_000_000
MAX_SIZE = 1024
MAX_RUNS = 1000


@dataclass
class EvalConfig:
    models: list[str] = field(default_factory=list)  # model folders, model.json files or checkpoints
    textures_dir: str = ""  # where the target images named in the models' metadata are
    out: str = "runs/eval"  # results.csv / results.json / images/ go here
    solvers: tuple[str, ...] = ("euler", "heun", "rk4")  # test solvers: fixed-step ones, and the adaptive bs3 and dopri5
    dts: tuple[float, ...] = (1.0, 0.5, 0.1)  # test step sizes of the fixed-step solvers
    rtol: float = 1e-3  # relative tolerance of the adaptive test solvers (bs3, dopri5)
    atol: float = 1e-6  # absolute tolerance of the adaptive test solvers
    dt_min: float = 1e-4  # adaptive solvers: a rejected step that would retry below this dt is an error
    dt_max: float = 10.0  # adaptive solvers: the largest step
    horizon: float = 1000.0  # time units simulated (steps = horizon / dt)
    window: float = 300.0  # the score averages the loss over the last `window` time units
    loss_every: float = 10.0  # time units between loss samples inside the window
    runs: int = 10  # independent runs (seeds seed .. seed + runs - 1), batched
    size: int = 128  # grid side
    seed: int = 1000  # first seed; the same seeds for every model, solver and dt (a paired design)
    divergence_bound: float = DEFAULT_DIVERGENCE_BOUND  # |s| above this counts as diverged
    noise_level: float | None = None  # for Noise-NCA checkpoints, which do not record it
    texture: str | None = None  # target for models whose metadata names none (imported checkpoints)
    train_solver: str | None = None  # training solver of imported checkpoints (files that record theirs keep it)
    solver_pattern: str | None = None  # imports' training solver from their file names, e.g. {solver}_{index}
    progress: bool = True
    device: str = "auto"  # auto (CUDA when present), cpu or cuda
    field_impl: str = "auto"  # the field's implementation: fast (hand-written, CPU), autograd (GPU), auto
    batch_cells: int = 4_000_000  # models run together until models x runs x size^2 reaches this (memory)


# The tightest rtol the evaluation accepts: states are float32 (about 6e-8 relative rounding per
# operation), so a tighter tolerance would be met by rounding noise, or never.
MIN_RTOL = 1e-6


def check_solver_settings(cfg: EvalConfig) -> None:
    """The test solvers and the adaptive solvers' settings (also checked by nca-study before it trains)."""
    if not cfg.solvers:
        raise ValueError("no test solvers")
    for s in cfg.solvers:
        check_test_solver(s)
    for name in ("rtol", "atol", "dt_min", "dt_max"):
        v = getattr(cfg, name)
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (math.isfinite(v) and v > 0):
            raise ValueError(f"--{name.replace('_', '-')} must be a positive finite number, got {v}")
    if not MIN_RTOL <= cfg.rtol < 1:
        raise ValueError(f"--rtol must be in [{MIN_RTOL:g}, 1) (float32 states cannot meet a tighter one), got {cfg.rtol}")
    if not cfg.dt_min < cfg.dt_max:
        raise ValueError(f"--dt-min must be below --dt-max, got {cfg.dt_min} and {cfg.dt_max}")
    if any(is_adaptive(s) for s in cfg.solvers) and math.isfinite(cfg.window) and cfg.loss_every > 0 and cfg.window / cfg.loss_every > MAX_STEPS:
        raise ValueError(f"window / loss_every = {cfg.window / cfg.loss_every:g} loss samples; at most {MAX_STEPS}")


def controller(cfg: EvalConfig) -> Controller:
    """The adaptive solvers' step-size controller (solvers.Controller: safety 0.9, factors 0.2-10)."""
    return Controller(rtol=cfg.rtol, atol=cfg.atol, dt_min=cfg.dt_min, dt_max=cfg.dt_max)


def eval_points(cfg: EvalConfig) -> list[tuple[str, float | None]]:
    """(test solver, dt) of every point: one per dt for a fixed-step solver, one (dt None) for an adaptive one."""
    return [(s, None) if is_adaptive(s) else (s, d) for s in cfg.solvers for d in ([None] if is_adaptive(s) else cfg.dts)]


def check_config(cfg: EvalConfig) -> None:
    """Refuse bad settings before any work: bad input must never be reported as divergence."""
    check_solver_settings(cfg)
    if not cfg.models:
        raise ValueError("no models to evaluate")
    if not (math.isfinite(cfg.divergence_bound) and cfg.divergence_bound > 0):
        raise ValueError(f"divergence_bound must be a positive finite number, got {cfg.divergence_bound}")
    if cfg.noise_level is not None:
        check_noise_level(cfg.noise_level)
    labels: dict[str, str] = {}
    for path in cfg.models:  # the label names the rows, the images and the cached partial
        if (label := model_label(path)) in labels:
            raise ValueError(f"{labels[label]} and {path} would both be reported as {label!r}; give each model its own folder name")
        labels[label] = path
    if not cfg.dts or any(not (d > 0 and math.isfinite(d)) for d in cfg.dts):
        raise ValueError(f"every dt must be positive and finite, got {cfg.dts}")
    if not (math.isfinite(cfg.horizon) and 0 < cfg.window <= cfg.horizon):
        raise ValueError(f"need 0 < window <= horizon, both finite, got window {cfg.window}, horizon {cfg.horizon}")
    if not all(is_adaptive(s) for s in cfg.solvers) and (steps := cfg.horizon / min(cfg.dts)) > MAX_STEPS:
        raise ValueError(f"horizon / dt = {steps:g} steps; at most {MAX_STEPS} per point")
    if not (math.isfinite(cfg.loss_every) and cfg.loss_every > 0):
        raise ValueError(f"loss_every must be positive and finite, got {cfg.loss_every}")
    if not 0 <= cfg.seed <= 2**32 - cfg.runs:
        raise ValueError(f"seed must be in [0, 2^32 - runs], got {cfg.seed}")
    if cfg.field_impl not in FIELD_IMPLS:
        raise ValueError(f"unknown field implementation {cfg.field_impl!r}; choose one of {', '.join(FIELD_IMPLS)}")
    if cfg.batch_cells < 1:
        raise ValueError(f"batch_cells must be at least 1, got {cfg.batch_cells}")
    resolve_device(cfg.device)
    if not (1 <= cfg.runs <= MAX_RUNS and 16 <= cfg.size <= MAX_SIZE):
        raise ValueError(f"need 1 <= runs <= {MAX_RUNS} and 16 <= size <= {MAX_SIZE}, got {cfg.runs}, {cfg.size}")


def sample_times(cfg: EvalConfig) -> list[float]:
    """The times the loss is sampled at under an adaptive solver: every loss_every time units
    after horizon - window, up to the horizon (the fixed-step points' sample times at dt = 1)."""
    start, out, j = cfg.horizon - cfg.window, [], 1
    while (t := start + j * cfg.loss_every) <= cfg.horizon * (1 + 1e-12):
        out.append(min(t, cfg.horizon))
        j += 1
    return out
