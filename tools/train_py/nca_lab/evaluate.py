"""Evaluation (docs/method.md section 3): every model x test solver x dt, N runs from fresh
seeds, the loss averaged over the final window.

Divergence criterion. A run is *diverged* as soon as its state holds a non-finite value or any
|s| > divergence_bound (default 10). Why 10: the overflow term trains every value into
[-1, 1] and converged models stay there (see the `max_abs` column), while an unstable
discretisation grows geometrically once it leaves that range, so a bound 10x the trained range
separates the two with a wide margin and catches a blow-up long before float32 overflows.
A diverged run has no score (NaN) and `diverged = true`; it is never reported as a large loss.

Adaptive test solvers (bs3, dopri5: solvers.EMBEDDED_PAIRS) approximate the exact flow of the
learned PDE to a tolerance (rtol, atol) instead of taking a fixed dt; the protocol's dt axis does
not apply to them (one point per solver, rows with dt = None). Everything else is as for the
fixed-step solvers: the same horizon in time units, the loss sampled at the same times (every
run lands exactly on each sample time and on the horizon), the same divergence criterion,
checked after every accepted step. Each row also records the steps accepted and rejected and the
median, smallest and largest accepted dt (run_points_adaptive).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import numbers
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
from tqdm import tqdm

from .atomic_file import write_atomic
from .checkpoint_import import load_any_model
from .images import load_target, save_rgb
from .loss import TextureLoss
from .model import NoiseNCA, check_finite_weights, check_noise_level, to_display_rgb, to_rgb
from .device import resolve_device
from .solvers import AdaptiveIntegrator, Controller, StepSizeTooSmall
from .tableaux import check_test_solver, get_pair, get_tableau, is_adaptive
from .stack import FIELD_IMPLS, ModelStack
from .threads import configure_threads
from .vgg import VGGFeatures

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


@dataclass
class PointResult:
    scores: list[float]  # per run, NaN where diverged
    diverged_time: list[float | None]  # per run, time of divergence
    max_abs: list[float]  # per run, largest |s| seen
    final_rgb: torch.Tensor  # [3, H, W] of run 0 at the end
    steps: list[dict] | None = None  # adaptive solvers, per run: accepted, rejected, dt_median, dt_min, dt_max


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


def sample_times(cfg: EvalConfig) -> list[float]:
    """The times the loss is sampled at under an adaptive solver: every loss_every time units
    after horizon - window, up to the horizon (the fixed-step points' sample times at dt = 1)."""
    start, out, j = cfg.horizon - cfg.window, [], 1
    while (t := start + j * cfg.loss_every) <= cfg.horizon * (1 + 1e-12):
        out.append(min(t, cfg.horizon))
        j += 1
    return out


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


def model_label(path: str) -> str:
    """A short name: the model's folder (runs/bubbly-rk4/export/model.json -> bubbly-rk4)."""
    p = Path(path)
    if p.name in ("model.json", "checkpoint.pt"):
        p = p.parent
    if p.name == "export":
        p = p.parent
    return p.stem if p.suffix in (".pt", ".pth") else p.name


def resolve_target(meta: dict, cfg: EvalConfig, model_path: str) -> Path:
    name = meta.get("texture") or cfg.texture
    if not name:
        raise ValueError(f"{model_path}: its metadata names no texture; pass --texture")
    candidate = Path(name)
    return candidate if candidate.is_file() else Path(cfg.textures_dir) / candidate.name


@dataclass
class _Loaded:
    path: str  # as given in cfg.models
    label: str
    model: NoiseNCA
    meta: dict
    target_path: Path
    partial: Path
    key: dict  # cache_key(...): what the cached results must match


ADAPTIVE_SETTINGS = ("rtol", "atol", "dt_min", "dt_max")


def _cache_settings(cfg: EvalConfig, device: torch.device) -> dict:
    """Every setting that can change a result (the batching and the field's implementation cannot).
    The adaptive solvers' settings count only where an adaptive solver is evaluated, so the cached
    results of fixed-step evaluations stay valid."""
    skip = ("models", "out", "progress", "batch_cells", "field_impl", "device")
    if not any(is_adaptive(s) for s in cfg.solvers):
        skip += ADAPTIVE_SETTINGS
    return {**{k: v for k, v in asdict(cfg).items() if k not in skip}, "device": device.type}


def _batches(items: list[_Loaded], cfg: EvalConfig) -> list[list[_Loaded]]:
    """Models of one shape, at most cfg.batch_cells cells (models x runs x size^2) per batch."""
    per_batch = max(1, cfg.batch_cells // (cfg.runs * cfg.size * cfg.size))
    by_shape: dict[tuple[int, int], list[_Loaded]] = {}
    for it in items:
        by_shape.setdefault((it.model.config.channels, it.model.config.hidden), []).append(it)
    return [group[i : i + per_batch] for group in by_shape.values() for i in range(0, len(group), per_batch)]


def weights_digest(model: NoiseNCA) -> str:
    """SHA-256 of the model's weights and seed noise level: what the cache of results is keyed by,
    with the settings (a folder name says nothing about what is inside it)."""
    h = hashlib.sha256(json.dumps(model.config.to_dict(), sort_keys=True).encode())
    for name, t in sorted(model.state_dict().items()):
        h.update(name.encode())
        h.update(t.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


def _file_digest(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None  # a missing target: loading it (when the model is evaluated) says so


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


def cache_key(model: NoiseNCA, meta: dict, target_path: Path) -> dict:
    """What a model's results depend on besides the settings: its weights, its target image's
    content, its loss, and the training labels its rows carry (never its folder name)."""
    return {
        "weights": weights_digest(model),
        "target": target_path.name,
        "target_sha256": _file_digest(target_path),
        "target_size": target_size(meta),
        "loss": meta.get("loss") or "ot",
        "train_solver": meta.get("solver"),
        "train_dt": meta.get("dt"),
    }


def _cached_rows(partial: Path, settings: dict, key: dict, expected_rows: int) -> list[dict] | None:
    """The rows saved for the same model and settings, or None. A partial that cannot be read is
    named in a warning, discarded and recomputed (it is replaced when the model is done)."""
    if not partial.exists():
        return None
    try:
        saved = json.loads(partial.read_text())
        same = saved["settings"] == settings and saved.get("key") == key
        rows = saved["rows"]
        if same and not (isinstance(rows, list) and len(rows) == expected_rows and all(isinstance(r, dict) and set(RESULT_COLUMNS) <= set(r) for r in rows)):
            raise ValueError(f"it holds {len(rows) if isinstance(rows, list) else 'no'} result rows, not {expected_rows}")
    except (ValueError, KeyError, TypeError, AttributeError, OSError) as e:  # ValueError: bad JSON, bad UTF-8, bad rows
        warnings.warn(f"{partial} is unreadable ({type(e).__name__}: {e}); discarding it and evaluating again")
        return None
    return rows if same else None


def evaluate_models(cfg: EvalConfig) -> list[dict]:
    """Rows, one per (model, test solver, dt, run), and the per-model results and images in cfg.out;
    resumable: a model whose results exist for the same weights and settings is read back.

    The models still to evaluate run together, in batches of cfg.batch_cells cells: one
    batched rollout per (test solver, dt) for all of them (run_points)."""
    check_config(cfg)
    configure_threads()
    device = resolve_device(cfg.device)
    out = Path(cfg.out)
    (out / "partial").mkdir(parents=True, exist_ok=True)
    settings = json.loads(json.dumps(_cache_settings(cfg, device)))
    done: dict[str, list[dict]] = {}
    todo: list[_Loaded] = []
    for model_path in cfg.models:
        label = model_label(model_path)
        partial = out / "partial" / f"{label}.json"
        model, meta = load_any_model(model_path, cfg.noise_level, solver=cfg.train_solver, solver_pattern=cfg.solver_pattern, device=device)
        check_finite_weights(model, model_path)  # load_any_model refuses them too; a result must never depend on that
        target = resolve_target(meta, cfg, model_path)
        key = cache_key(model, meta, target)
        cached = _cached_rows(partial, settings, key, len(eval_points(cfg)) * cfg.runs)
        if cached is not None:
            done[model_path] = cached
        else:
            todo.append(_Loaded(model_path, label, model.eval(), meta, target, partial, key))
    vgg = VGGFeatures().to(device) if todo else None
    points = eval_points(cfg)
    for batch in _batches(todo, cfg):
        loss_fns = [TextureLoss(load_target(it.target_path, target_size(it.meta)).to(device), it.meta.get("loss") or "ot", vgg=vgg) for it in batch]
        stack = ModelStack([it.model for it in batch], cfg.field_impl)
        batch_rows: list[list[dict]] = [[] for _ in batch]
        desc = batch[0].label if len(batch) == 1 else f"{len(batch)} models"
        for solver, dt in tqdm(points, desc=desc, disable=not cfg.progress):
            try:
                results = run_points(stack, loss_fns, solver, dt, cfg)
            except StepSizeTooSmall as e:
                raise ValueError(f"{', '.join(it.label for it in batch)}: {e}") from None
            for it, res, model_rows in zip(batch, results, batch_rows):
                save_rgb(res.final_rgb, out / "images" / (f"{it.label}__{solver}.png" if dt is None else f"{it.label}__{solver}__dt{dt:g}.png"))
                model_rows += _point_rows(it, solver, dt, res, cfg)
        for it, model_rows in zip(batch, batch_rows):
            write_atomic(it.partial, json.dumps({"settings": settings, "key": it.key, "rows": model_rows}))
            done[it.path] = model_rows
    return [row for p in cfg.models for row in done[p]]


def evaluate(cfg: EvalConfig) -> list[dict]:
    """evaluate_models, then results.csv and results.json in cfg.out."""
    rows = evaluate_models(cfg)
    write_results(rows, Path(cfg.out))
    return rows


def _point_rows(it: _Loaded, solver: str, dt: float | None, res: PointResult, cfg: EvalConfig) -> list[dict]:
    """One row per run; an adaptive solver (dt None) counts accepted steps and adds its step-size record."""
    if dt is None:
        extras = [
            {"steps": st["accepted"], "rtol": cfg.rtol, "atol": cfg.atol, "rejected_steps": st["rejected"],
             "dt_median": st["dt_median"], "dt_min": st["dt_min"], "dt_max": st["dt_max"]}
            for st in res.steps or []
        ]  # fmt: skip
    else:
        extras = [{"steps": max(1, round(cfg.horizon / dt))} for _ in range(cfg.runs)]
    return [
        {
            "model": it.label,
            "texture": it.target_path.stem,
            "train_solver": it.meta.get("solver"),
            "train_dt": it.meta.get("dt"),
            "test_solver": solver,
            "dt": dt,
            "run": r,
            "seed": cfg.seed + r,
            "steps": extra["steps"],
            "diverged": res.diverged_time[r] is not None,
            "diverged_time": res.diverged_time[r],
            "score": None if math.isnan(res.scores[r]) else res.scores[r],
            "max_abs": res.max_abs[r],
            **{k: v for k, v in extra.items() if k != "steps"},
        }
        for r, extra in enumerate(extras)
    ]


RESULT_COLUMNS = ["model", "texture", "train_solver", "train_dt", "test_solver", "dt", "run", "seed", "steps", "diverged", "diverged_time", "score", "max_abs"]
# The rows of adaptive solvers also carry these (dt is None there; steps counts the accepted steps);
# results.csv has these columns only when some row does.
ADAPTIVE_COLUMNS = ["rtol", "atol", "rejected_steps", "dt_median", "dt_min", "dt_max"]


def write_results(rows: list[dict], out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(rows, indent=0))
    columns = RESULT_COLUMNS + (ADAPTIVE_COLUMNS if any("dt_median" in r for r in rows) else [])
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r[k]) for k in columns})


# How results.csv's text reads back into results.json's values (an empty cell is None).
_CSV_INTS = {"run", "seed", "steps", "rejected_steps"}
_CSV_FLOATS = {"train_dt", "dt", "diverged_time", "score", "max_abs", "rtol", "atol", "dt_median", "dt_min", "dt_max"}


def _csv_value(column: str, text: str):
    if text == "":
        return None
    if column == "diverged":
        if text not in ("True", "False"):
            raise ValueError(f"diverged is {text!r}, not True or False")
        return text == "True"
    if column in _CSV_INTS:
        return int(text)
    if column in _CSV_FLOATS:
        return float(text)
    return text


def _read_results_csv(p: Path) -> list[dict]:
    """results.csv's rows as results.json has them: the committed results under docs/ keep only the CSV."""
    with open(p, newline="") as f:
        reader = csv.DictReader(f)
        if not set(RESULT_COLUMNS) <= set(reader.fieldnames or []):
            raise ValueError(f"{p} is not an nca-eval results file: its header lacks {sorted(set(RESULT_COLUMNS) - set(reader.fieldnames or []))}")
        try:
            # A fixed-step row has no adaptive columns in results.json; results.csv leaves them empty.
            return [{k: _csv_value(k, v) for k, v in row.items() if not (k in ADAPTIVE_COLUMNS and v == "")} for row in reader]
        except (ValueError, TypeError) as e:
            raise ValueError(f"{p} is not an nca-eval results file: line {reader.line_num}: {e}") from None


def read_results(path: str | Path) -> list[dict]:
    """nca-eval's rows from its output folder (results.json), its results.json or its results.csv."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.json"
    try:
        if p.suffix == ".csv":
            return _read_results_csv(p)
        rows = json.loads(p.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"no evaluation results at {p}; run nca-eval first") from None
    except (json.JSONDecodeError, UnicodeDecodeError, IsADirectoryError) as e:
        raise ValueError(f"{p} is not an nca-eval results file: {e}") from None
    if not isinstance(rows, list) or (rows and not set(RESULT_COLUMNS) <= set(rows[0])):
        raise ValueError(f"{p} is not an nca-eval results file")
    return rows
