"""The whole study: train one model per (texture, training solver), evaluate every model with every
test solver and dt, then write Tables II-VI (Markdown + CSV) and the figures.

Every stage is resumable: a trained model is reused when its export exists (an interrupted
training resumes from its checkpoint), and evaluation reuses finished models' partial results.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace
from pathlib import Path

from .atomic_file import write_atomic, write_csv
from .device import resolve_device
from .eval_config import EvalConfig, check_config, check_solver_settings
from .eval_results import read_results, write_results
from .job_runner import CONNECT_TIMEOUT_S, run_jobs
from .jobs import EvalJob, TrainJob
from .study_plots import plot_effect_sizes, plot_loss_vs_dt, texture_grid
from .reference_flow import reference_tables
from .study_primary import primary_tables
from .trajectories import VALIDATION_LADDER, VALIDATION_SETTINGS, read_trajectories
from .variance_components import variance_tables
from .study_tables import (
    aggregate, aggregate_exact, all_textures, axes, convergence_table, exact_flow_table, exact_keys, loss_table, per_texture_table, to_markdown, wilcoxon_tables,
)  # fmt: skip
from .train_config import TrainConfig

PAPER_TEXTURES = (
    "banded_0037 bubbly_0101 bumpy_0081 calm_water_4 chequered_0050 cobwebbed_0059 cracked_0085 crosshatched_0121 "
    "dotted_0201 fibrous_0145 flames grid_0002 honeycombed_0061 ink interlaced_0081 polka-dotted_0121 sea_2 smoke_2 "
    "spiralled_0040 woven_0121"
).split()


@dataclass
class Preset:
    textures: tuple[str, ...]  # texture names (files in textures_dir, any extension)
    train_solvers: tuple[str, ...]  # one model per texture and training solver
    train: TrainConfig  # the template for every training run (image and out_dir filled in)
    eval: EvalConfig  # the template for the evaluation (models filled in)


PRESETS: dict[str, Preset] = {
    # The seed paper: 20 textures, 128 px, 3000 iterations, 1000 time units, 10 runs. GPU-scale.
    # Checkpoints every 50 iterations, so a run cut off at a time limit loses little.
    "paper": Preset(tuple(PAPER_TEXTURES), ("euler", "heun", "rk4"), TrainConfig(checkpoint_every=50), EvalConfig()),
    # The whole pipeline on a 2-core CPU in about 10 minutes: 3 textures at 64 px, batch 2,
    # 150 iterations, a 48-time-unit horizon. It shows the pipeline working, not the paper's result.
    "quick": Preset(
        ("bubbly_0101", "chequered_0050", "dotted_0201"),
        ("euler", "heun", "rk4"),
        TrainConfig(iterations=150, image_size=64, seed_size=64, pool_size=64, batch_size=2, rollout_min=8, rollout_max=16, lr_milestones=(100, 130), checkpoint_every=50),
        EvalConfig(horizon=48.0, window=16.0, loss_every=4.0, runs=3, size=64, dts=(1.0, 0.5, 0.1)),
    ),
    # What the test suite runs: every stage, tiny.
    "smoke": Preset(
        ("bubbly_0101", "dotted_0201"),
        ("euler", "heun", "rk4"),
        TrainConfig(iterations=3, image_size=32, seed_size=32, pool_size=8, batch_size=2, rollout_min=2, rollout_max=4, loss_samples=128, checkpoint_every=2),
        EvalConfig(horizon=4.0, window=2.0, loss_every=1.0, runs=2, size=32, dts=(1.0, 0.5)),
    ),
}


def find_texture(textures_dir: Path, name: str) -> Path:
    matches = sorted(p for p in textures_dir.glob(f"{name}.*") if p.suffix.lower() in (".jpg", ".jpeg", ".png"))
    if not matches:
        raise FileNotFoundError(f"texture {name!r} not found in {textures_dir}")
    return matches[0]


CPU_TRAIN_GROUP = 1


@dataclass
class Execution:
    """How the study's jobs run (job_runner.py); none of it changes a result."""

    scheduler: str | None = None  # None: local worker processes; "local": a Dask LocalCluster; else a Dask scheduler address
    workers: int = 1  # local processes or LocalCluster workers
    train_group: int = 0  # textures per training job (one batched computation); 0: 1 on the CPU, all of a solver's on CUDA
    eval_chunk: int = 0  # models per evaluation job; 0: all models in one job
    device: str = "auto"  # auto (CUDA when present), cpu or cuda, for training and evaluation
    connect_timeout: float = CONNECT_TIMEOUT_S  # seconds to reach a scheduler ADDRESS


def _chunks(items: list, size: int) -> list[list]:
    size = size if size > 0 else max(len(items), 1)
    return [items[i : i + size] for i in range(0, len(items), size)]


def _default_group(device: str) -> int:
    """Textures per training job: on the CPU a batch of models gains at most 14% (64 px, K = 4)
    and loses at 128 px to memory traffic (docs/scale.md), so one model per job; a GPU wants them all."""
    return 0 if resolve_device(device).type == "cuda" else CPU_TRAIN_GROUP


def training_jobs(preset: Preset, textures_dir: Path, out: Path, progress: bool, ex: Execution) -> list[TrainJob]:
    """One job per training solver and group of textures: its models train as one batch."""
    images = [(tex, find_texture(textures_dir, tex)) for tex in preset.textures]
    jobs = []
    for solver in preset.train_solvers:
        cfgs = [
            replace(preset.train, image=str(image), out_dir=str(out / "models" / f"{tex}-{solver}"), solver=solver, progress=progress, device=ex.device)
            for tex, image in images
        ]
        jobs += [TrainJob(group) for group in _chunks(cfgs, ex.train_group or _default_group(ex.device))]
    return jobs


def train_all(preset: Preset, textures_dir: Path, out: Path, progress: bool, ex: Execution | None = None) -> list[str]:
    """Train (or reuse) every model; returns their export folders, texture by texture."""
    ex = ex or Execution()
    exports = [e for group in run_jobs(training_jobs(preset, textures_dir, out, progress, ex), ex.scheduler, ex.workers, ex.connect_timeout) for e in group]
    by_name = {Path(e).parent.name: e for e in exports}
    return [by_name[f"{tex}-{solver}"] for tex in preset.textures for solver in preset.train_solvers]


def evaluate_all(ecfg: EvalConfig, ex: Execution) -> list[dict]:
    """Evaluation jobs over chunks of models (each one batched evaluation); results.json and
    results.csv of all rows in ecfg.out."""
    jobs = [EvalJob(replace(ecfg, models=chunk, device=ex.device)) for chunk in _chunks(list(ecfg.models), ex.eval_chunk)]
    rows = [row for part in run_jobs(jobs, ex.scheduler, ex.workers, ex.connect_timeout) for row in part]
    write_results(rows, Path(ecfg.out))
    return rows


def divergence_notes(rows: list[dict]) -> dict[tuple, str]:
    """(model, test solver, dt) -> "diverged k/n, t = a-b (step s)" for every point with a diverged run."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["model"], r["test_solver"], r["dt"]), []).append(r)
    notes = {}
    for (model, solver, dt), rs in groups.items():
        times = sorted(float(r["diverged_time"]) for r in rs if r["diverged"] and r.get("diverged_time") is not None)
        if not any(r["diverged"] for r in rs):
            continue
        when = "" if not times else f"\nt = {times[0]:g}" + (f"-{times[-1]:g}" if times[-1] != times[0] else "")
        step = f" (step {round(times[0] / dt)})" if times and dt else ""
        notes[(model, solver, dt)] = f"diverged {sum(r['diverged'] for r in rs)}/{len(rs)}{when}{step}"
    return notes


def write_tables(rows: list[dict], out: Path, images_dir: Path | list[Path] | None = None, replicate_rows: list[dict] | None = None,
                 reference_rows: list[dict] | None = None, trajectory_rows: list[dict] | None = None) -> dict[str, list[dict]]:  # fmt: skip
    """Tables as Markdown (tables.md) and one CSV each, plus the figures. Rows of adaptive test
    solvers (the exact flow) add exact columns to Tables II and III and the exact_flow table.
    The pre-registered primary comparison (study_primary.py) leads; replicate_rows, the seed
    replicates' evaluation, add its confirmatory test and the variance components
    (variance_components.py) and enter no other table. reference_rows (the reference-flow
    validation's further settings) and trajectory_rows (nca-trajectories) add the validation's
    tables (reference_flow.py), made from every row given."""
    points, exact = aggregate(rows), aggregate_exact(rows)
    ax = axes(points)
    primary, primary_textures = primary_tables(rows, replicate_rows)
    tables = {
        "primary": primary,
        "primary_per_texture": primary_textures,
        "table2_convergence": convergence_table(points, ax, exact),
        "table3_loss": loss_table(points, ax, exact),
        "table3_per_texture": per_texture_table(points, ax, exact),
        **wilcoxon_tables(points, ax),
    }
    if exact:
        tables["exact_flow"] = exact_flow_table(exact)
    if replicate_rows:
        tables.update(variance_tables(rows, replicate_rows))
    if reference_rows or trajectory_rows:
        tables.update(reference_tables(rows + (reference_rows or []), trajectory_rows, VALIDATION_SETTINGS, VALIDATION_LADDER))
    out.mkdir(parents=True, exist_ok=True)
    titles = {
        "primary": "The pre-registered primary comparison: RK4- vs Euler-trained under RK4 at dt 0.1 (median paired relative difference, 95% bootstrap CI, Wilcoxon)",
        "primary_per_texture": "The primary comparison texture by texture (each cell's loss: mean over runs, then over training seeds)",
        "table2_convergence": "Table II: convergence ratio (share of textures with no diverged run)",
        "table3_loss": "Table III: mean loss over converged textures",
        "table3_per_texture": "Table III per texture: each model's mean loss over its runs (diverged: diverged runs / runs)",
        "table4_train_solvers": "Table IV: training solvers compared (paired over textures, fixed test solver and dt)",
        "table5_test_solvers": "Table V: test solvers compared (paired over textures, fixed training solver and dt)",
        "table6_step_sizes": "Table VI: step sizes compared (paired over textures, fixed train-test pair)",
        "exact_flow": "The exact flow: adaptive test solvers per training solver (convergence ratio, loss, the dt the controller settled on)",
        "seed_spread": "Seed spread: per cell, the sd over training seeds of the models' losses (median and largest over the replicated textures), beside the run sd within a model",
        "solver_vs_seed": "Training solvers against seed noise: B - A on the seeds' means, and |B - A| over the noise of a single-seed difference (sqrt(2) x seed sd)",
        "variance_components": "Variance components of log loss (MixedLM, REML): texture, training seed, test run; the training solvers' fixed effects",
        "reference_ladder": "The reference flow: each dopri5 tolerance against the next tighter one (models whose mean loss agrees within the run sd)",
        "reference_validation": "The reference flow per model and setting: loss, steps accepted and rejected, state difference from the tightest setting",
        "discretisation_gap": "The discretisation gap: each model's loss at its training point minus its loss under the chosen reference",
        "discretisation_gap_tests": "The discretisation gap between training solvers (relative gap, paired over textures; Wilcoxon, Holm over the pairs)",
    }
    textures = all_textures(ax, exact)
    md = [f"# Study results\n\n{len(textures)} textures: {', '.join(textures)}.\n"
          "Wilcoxon: two-sided signed-rank test of A vs B; `median_diff` = median of A - B; "
          "`A lower` means A had the lower (better) loss; `p_holm`: Holm-adjusted within its table (one family each).\n"]
    if exact:
        md.append("Exact flow: the adaptive test solvers (bs3, dopri5) at their tolerances, the horizon and loss window of "
                  "the fixed-step points. `exact SOLVER` columns of Tables II and III hold the row's training solver's "
                  "value; `dt median` is the median over converged runs of each run's median accepted dt, `dt min` / "
                  "`dt max` the extremes of their accepted dts (steps cut to land on a loss sample time left out).\n")
    for name, rows_ in tables.items():
        md.append(f"## {titles[name]}\n\n{to_markdown(rows_)}")
        if rows_:
            write_csv(out / f"{name}.csv", rows_, list(rows_[0]))
        else:
            write_atomic(out / f"{name}.csv", "")
    write_atomic(out / "tables.md", "\n".join(md))
    if points:
        plot_loss_vs_dt(points, ax, out / "loss_vs_dt.png")
        plot_effect_sizes(points, ax, out / "effect_sizes.png")
    images_dirs = [d for d in ([images_dir] if isinstance(images_dir, Path) else images_dir or []) if d.exists()]
    if images_dirs:
        models = sorted({r["model"] for r in rows})
        texture_grid(images_dirs, models, ax.test, ax.dts, out / "textures.png", list(dict.fromkeys(k[0] for k in exact_keys(exact))), divergence_notes(rows))
    return tables


def run_study(preset_name: str, textures_dir: Path, out: Path, progress: bool = True, overrides: dict | None = None, ex: Execution | None = None) -> dict:
    try:
        preset = PRESETS[preset_name]
    except KeyError:
        raise ValueError(f"unknown preset {preset_name!r}; choose one of {', '.join(PRESETS)}") from None
    if overrides:
        preset = replace(preset, **overrides)
    check_solver_settings(preset.eval)  # before any training
    ex = ex or Execution()
    timings = {}
    t0 = time.perf_counter()
    exports = train_all(preset, textures_dir, out, progress, ex)
    timings["train_seconds"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    ecfg = replace(preset.eval, models=exports, textures_dir=str(textures_dir), out=str(out / "eval"), progress=progress)
    rows = evaluate_all(ecfg, ex)
    timings["eval_seconds"] = time.perf_counter() - t1
    tables = write_tables(rows, out, out / "eval" / "images")
    timings["total_seconds"] = time.perf_counter() - t0
    write_atomic(out / "timings.json", json.dumps(timings, indent=2))
    return {"tables": tables, "rows": rows, "timings": timings}


def study_models(models: list[str], ecfg: EvalConfig, out: Path, ex: Execution | None = None) -> dict:
    """The tables from any set of models (ours or imported): evaluate them, then Tables II-VI.
    Each model's texture and training solver come from its metadata, or for imports from
    ecfg.texture / train_solver / solver_pattern."""
    ex = ex or Execution()
    ecfg = replace(ecfg, models=models, out=str(out / "eval"))
    check_config(ecfg)  # here, before any job starts
    rows = evaluate_all(ecfg, ex)
    return {"tables": write_tables(rows, out, out / "eval" / "images"), "rows": rows}


def _read_all(paths: list[Path], seen: set[tuple]) -> list[dict]:
    """The rows of several nca-eval outputs; the same (model, test solver, dt, run) twice is an error."""
    rows = [row for p in paths for row in read_results(p)]
    for r in rows:
        key = (r["model"], r["test_solver"], r["dt"], r.get("rtol"), r.get("atol"), r["run"])
        if key in seen:
            raise ValueError(f"the nca-eval outputs overlap: {r['model']} under {r['test_solver']} (dt {r['dt']}, run {r['run']}) is in more than one")
        seen.add(key)
    return rows


def tables_from_results(results: str | Path | list[str | Path], out: Path, replicates: list[str | Path] | None = None,
                        reference: list[str | Path] | None = None, trajectories: str | Path | None = None) -> dict:  # fmt: skip
    """The tables of one or more nca-eval outputs together (e.g. the fixed-step points and, from a
    second run, the exact flow); replicates: the seed replicates' nca-eval outputs, for the
    primary comparison's confirmatory test (docs/results/README.md, "Pre-registration") and the
    variance components; reference: the reference-flow validation's further nca-eval outputs;
    trajectories: its nca-trajectories output (a folder or its trajectories.csv)."""
    paths = [Path(r) for r in (results if isinstance(results, list) else [results])]
    seen: set[tuple] = set()
    rows = _read_all(paths, seen)
    replicate_rows = _read_all([Path(r) for r in replicates], seen) if replicates else None
    reference_rows = _read_all([Path(r) for r in reference], seen) if reference else None
    trajectory_rows = read_trajectories(Path(trajectories)) if trajectories else None
    images = [p / "images" if p.is_dir() else p.parent / "images" for p in paths]
    return write_tables(rows, out, images, replicate_rows, reference_rows, trajectory_rows)


