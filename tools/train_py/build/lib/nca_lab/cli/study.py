"""nca-study: the whole study (train, evaluate, Tables II-VI, figures) from a preset; the tables
from any given set of models (--models); or the tables alone from existing nca-eval results.

Jobs (training groups, evaluation chunks) run here in order by default, in local worker
processes with --workers N, or on Dask with --scheduler local|ADDRESS.

--test-solvers replaces the preset's test solvers; the adaptive ones (bs3, dopri5) test the
exact flow at --rtol / --atol and add the exact-flow columns and table."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from ..device import DEVICES
from ..eval_config import check_solver_settings
from ..job_runner import CONNECT_TIMEOUT_S
from ..output_lock import exclusive_output
from ..study import PRESETS, Execution, run_study, study_models, tables_from_results
from .common import Parser, check_output_dir, run_cli


def parser() -> argparse.ArgumentParser:
    p = Parser(prog="nca-study", description=__doc__)
    p.add_argument("--preset", choices=sorted(PRESETS), default="quick", help="scale of the study (default: quick); with --models, its evaluation settings")
    p.add_argument("--textures-dir", default="data/textures", help="folder of the texture images")
    p.add_argument("--out", default=None, help="output folder (default: runs/study-PRESET)")
    p.add_argument("--from-eval", nargs="+", default=None, metavar="EVAL_OUT",
                   help="skip training and evaluation: make the tables from these nca-eval outputs (merged, e.g. fixed-step and exact-flow runs)")
    p.add_argument("--replicates", nargs="+", default=None, metavar="EVAL_OUT",
                   help="with --from-eval: the seed replicates' nca-eval outputs, for the primary comparison's confirmatory test (they enter no other table)")
    p.add_argument("--reference", nargs="+", default=None, metavar="EVAL_OUT",
                   help="with --from-eval: the reference-flow validation's further nca-eval outputs (dopri5 at 1e-4 and 1e-5, bs3, rk4 at dt 0.05)")
    p.add_argument("--trajectories", default=None, metavar="DIR", help="with --from-eval: nca-trajectories' output, for the reference-flow validation")
    p.add_argument("--models", nargs="+", default=None, help="skip training: evaluate these models (folders, model.json, checkpoints, imports) and make the tables")
    p.add_argument("--train-solver", default=None, help="with --models: training solver of imported checkpoints")
    p.add_argument("--solver-pattern", default=None, help="with --models: imports' training solver from their file names, e.g. '{solver}_{index}'")
    p.add_argument("--noise-level", type=float, default=None, help="with --models: seed noise level of imports that do not record one")
    p.add_argument("--texture", default=None, help="with --models: target of imports whose metadata names none")
    p.add_argument("--test-solvers", nargs="+", default=None, metavar="SOLVER",
                   help="test solvers instead of the preset's (euler heun rk4): fixed-step ones and the adaptive bs3, dopri5")
    p.add_argument("--rtol", type=float, default=None, help="relative tolerance of the adaptive test solvers (default: 1e-3)")
    p.add_argument("--atol", type=float, default=None, help="absolute tolerance of the adaptive test solvers (default: 1e-6)")
    p.add_argument("--dt-min", type=float, default=None, help="adaptive test solvers: a rejected step below this dt is an error (default: 1e-4)")
    p.add_argument("--dt-max", type=float, default=None, help="adaptive test solvers: the largest step (default: 10)")
    p.add_argument("--device", choices=DEVICES, default="auto", help="auto (CUDA when present), cpu or cuda (default: auto)")
    p.add_argument("--scheduler", default=None, help="run the jobs on Dask: 'local' (a LocalCluster) or a scheduler address (tcp://host:8786)")
    p.add_argument("--scheduler-timeout", type=float, default=CONNECT_TIMEOUT_S, metavar="SECONDS",
                   help=f"with --scheduler ADDRESS: how long to try to reach it (default: {CONNECT_TIMEOUT_S:g})")
    p.add_argument("--workers", type=int, default=1, help="local worker processes, or LocalCluster workers (default: 1)")
    p.add_argument("--train-group", type=int, default=0, help="textures per training job, trained as one batch (default 0: 1 on the CPU, all of a solver's on CUDA)")
    p.add_argument("--eval-chunk", type=int, default=0, help="models per evaluation job (default 0: all in one)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def _main() -> None:
    args = parser().parse_args()
    if args.workers < 1 or args.train_group < 0 or args.eval_chunk < 0:
        raise ValueError("--workers must be at least 1, --train-group and --eval-chunk at least 0")
    if not 0 < args.scheduler_timeout <= 3600:
        raise ValueError(f"--scheduler-timeout must be between 0 and 3600 seconds, got {args.scheduler_timeout:g}")
    out = check_output_dir(args.out or f"runs/study-{args.preset}", "--out")
    ex = Execution(args.scheduler, args.workers, args.train_group, args.eval_chunk, args.device, args.scheduler_timeout)
    template = PRESETS[args.preset].eval
    solver_flags = {
        "solvers": tuple(args.test_solvers) if args.test_solvers else None, "rtol": args.rtol, "atol": args.atol, "dt_min": args.dt_min, "dt_max": args.dt_max,
    }
    template = replace(template, **{k: v for k, v in solver_flags.items() if v is not None})
    check_solver_settings(template)  # before any training
    if (args.replicates or args.reference or args.trajectories) and not args.from_eval:
        raise ValueError("--replicates, --reference and --trajectories go with --from-eval (the first training runs' results)")
    with exclusive_output(out, "--out"):
        _run(args, out, ex, template)


def _run(args: argparse.Namespace, out: Path, ex: Execution, template) -> None:
    """The study's work, under the lock of its output folder."""
    if args.from_eval:
        tables_from_results(args.from_eval, out, args.replicates, args.reference, args.trajectories)
    elif args.models:
        ecfg = replace(
            template, textures_dir=args.textures_dir, progress=not args.no_progress, train_solver=args.train_solver,
            solver_pattern=args.solver_pattern, noise_level=args.noise_level, texture=args.texture,
        )
        study_models(args.models, ecfg, out, ex)
    else:
        overrides = {"eval": template} if template != PRESETS[args.preset].eval else None
        res = run_study(args.preset, Path(args.textures_dir), out, progress=not args.no_progress, overrides=overrides, ex=ex)
        t = res["timings"]
        print(f"train {t['train_seconds']:.0f} s, eval {t['eval_seconds']:.0f} s, total {t['total_seconds']:.0f} s")
    print((out / "tables.md").read_text())
    print(f"tables (Markdown and CSV) and figures in {out}")


def main() -> None:
    run_cli(_main)
