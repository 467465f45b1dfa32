"""Evaluation (../shared/DESIGN.md section 3): every model x test solver x dt, N runs from fresh
seeds, the loss averaged over the final window.

Divergence criterion. A run is *diverged* as soon as its state holds a non-finite value or any
|s| > divergence_bound (default 10). Why 10: the overflow term trains every value into
[-1, 1] and converged models stay there (see the `max_abs` column), while an unstable
discretisation grows geometrically once it leaves that range, so a bound 10x the trained range
separates the two with a wide margin and catches a blow-up long before float32 overflows.
A diverged run has no score (NaN) and `diverged = true`; it is never reported as a large loss.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
from tqdm import tqdm

from .checkpoint_import import load_any_model
from .images import load_target, save_rgb
from .loss import TextureLoss
from .model import NoiseNCA, to_display_rgb, to_rgb
from .solvers import get_tableau
from .threads import configure_threads

DEFAULT_DIVERGENCE_BOUND = 10.0


@dataclass
class EvalConfig:
    models: list[str] = field(default_factory=list)  # model folders, model.json files or checkpoints
    textures_dir: str = ""  # where the target images named in the models' metadata are
    out: str = "runs/eval"  # results.csv / results.json / images/ go here
    solvers: tuple[str, ...] = ("euler", "heun", "rk4")  # test solvers
    dts: tuple[float, ...] = (1.0, 0.5, 0.1)  # test step sizes
    horizon: float = 1000.0  # time units simulated (steps = horizon / dt)
    window: float = 300.0  # the score averages the loss over the last `window` time units
    loss_every: float = 10.0  # time units between loss samples inside the window
    runs: int = 10  # independent runs (seeds seed .. seed + runs - 1), batched
    size: int = 128  # grid side
    seed: int = 1000  # first seed; the same seeds for every model, solver and dt (a paired design)
    divergence_bound: float = DEFAULT_DIVERGENCE_BOUND  # |s| above this counts as diverged
    noise_level: float | None = None  # for Noise-NCA checkpoints, which do not record it
    texture: str | None = None  # target for models whose metadata names none (imported checkpoints)
    progress: bool = True


@dataclass
class PointResult:
    scores: list[float]  # per run, NaN where diverged
    diverged_time: list[float | None]  # per run, time of divergence
    max_abs: list[float]  # per run, largest |s| seen
    final_rgb: torch.Tensor  # [3, H, W] of run 0 at the end


def _check(cfg: EvalConfig) -> None:
    for s in cfg.solvers:
        get_tableau(s)
    if not cfg.models:
        raise ValueError("no models to evaluate")
    if any(not (d > 0 and math.isfinite(d)) for d in cfg.dts):
        raise ValueError(f"every dt must be positive, got {cfg.dts}")
    if not 0 < cfg.window <= cfg.horizon:
        raise ValueError(f"need 0 < window <= horizon, got window {cfg.window}, horizon {cfg.horizon}")
    if cfg.runs < 1 or cfg.size < 16:
        raise ValueError(f"need runs >= 1 and size >= 16, got {cfg.runs}, {cfg.size}")


@torch.no_grad()
def run_point(model: NoiseNCA, loss_fn: TextureLoss, solver: str, dt: float, cfg: EvalConfig) -> PointResult:
    """One (model, test solver, dt) point: cfg.runs runs batched."""
    tableau = get_tableau(solver)
    steps = max(1, round(cfg.horizon / dt))
    window_start = max(0, round((cfg.horizon - cfg.window) / dt))
    sample_every = max(1, round(cfg.loss_every / dt))
    x = model.seed(cfg.seed, cfg.runs, cfg.size, cfg.size).contiguous(memory_format=torch.channels_last)
    alive = torch.ones(cfg.runs, dtype=torch.bool)
    diverged_time: list[float | None] = [None] * cfg.runs
    max_abs = torch.zeros(cfg.runs)
    totals, counts = torch.zeros(cfg.runs), 0
    gen = torch.Generator().manual_seed(cfg.seed)  # the loss's feature sampling, reproducible
    for step in range(1, steps + 1):
        x = model.step(x, tableau, dt)
        peak = x.abs().amax(dim=(1, 2, 3))
        bad = alive & ~(peak <= cfg.divergence_bound)  # ~(<=) also catches NaN
        if bad.any():
            for r in bad.nonzero().flatten().tolist():
                diverged_time[r] = step * dt
            alive &= ~bad
            x[bad] = 0.0  # park diverged runs so inf/NaN arithmetic does not slow the batch
        max_abs = torch.where(alive, torch.maximum(max_abs, peak), max_abs)
        if step > window_start and (step - window_start) % sample_every == 0:
            totals += loss_fn(to_rgb(x), gen)
            counts += 1
        if not alive.any():
            break
    if counts == 0:  # a horizon shorter than one sample interval: score the final state
        totals, counts = loss_fn(to_rgb(x), gen), 1
    scores = torch.where(alive, totals / counts, torch.full_like(totals, float("nan")))
    return PointResult(scores.tolist(), diverged_time, max_abs.tolist(), to_display_rgb(x[:1])[0].contiguous())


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


def evaluate(cfg: EvalConfig) -> list[dict]:
    """Rows, one per (model, test solver, dt, run); resumable: finished models are read back."""
    _check(cfg)
    configure_threads()
    out = Path(cfg.out)
    (out / "partial").mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    for model_path in cfg.models:
        label = model_label(model_path)
        partial = out / "partial" / f"{label}.json"
        settings = {k: v for k, v in asdict(cfg).items() if k not in ("models", "out", "progress")}
        if partial.exists():
            saved = json.loads(partial.read_text())
            if saved["settings"] == json.loads(json.dumps(settings)):
                rows += saved["rows"]
                continue
        model, meta = load_any_model(model_path, cfg.noise_level)
        model.eval()
        target_path = resolve_target(meta, cfg, model_path)
        loss_fn = TextureLoss(load_target(target_path, cfg.size), meta.get("loss") or "ot")
        model_rows = []
        points = [(s, d) for s in cfg.solvers for d in cfg.dts]
        for solver, dt in tqdm(points, desc=label, disable=not cfg.progress):
            res = run_point(model, loss_fn, solver, dt, cfg)
            save_rgb(res.final_rgb, out / "images" / f"{label}__{solver}__dt{dt:g}.png")
            for r in range(cfg.runs):
                model_rows.append(
                    {
                        "model": label,
                        "texture": target_path.stem,
                        "train_solver": meta.get("solver"),
                        "train_dt": meta.get("dt"),
                        "test_solver": solver,
                        "dt": dt,
                        "run": r,
                        "seed": cfg.seed + r,
                        "steps": max(1, round(cfg.horizon / dt)),
                        "diverged": res.diverged_time[r] is not None,
                        "diverged_time": res.diverged_time[r],
                        "score": None if math.isnan(res.scores[r]) else res.scores[r],
                        "max_abs": res.max_abs[r],
                    }
                )
        partial.write_text(json.dumps({"settings": settings, "rows": model_rows}))
        rows += model_rows
    write_results(rows, out)
    return rows


RESULT_COLUMNS = ["model", "texture", "train_solver", "train_dt", "test_solver", "dt", "run", "seed", "steps", "diverged", "diverged_time", "score", "max_abs"]


def write_results(rows: list[dict], out: Path) -> None:
    import csv

    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(rows, indent=0))
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=RESULT_COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in RESULT_COLUMNS})


def read_results(path: str | Path) -> list[dict]:
    p = Path(path)
    if p.is_dir():
        p = p / "results.json"
    try:
        rows = json.loads(p.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"no evaluation results at {p}; run nca-eval first") from None
    if not isinstance(rows, list) or (rows and not set(RESULT_COLUMNS) <= set(rows[0])):
        raise ValueError(f"{p} is not an nca-eval results file")
    return rows
