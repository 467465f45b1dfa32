"""nca-eval: every model x test solver x dt, N runs each; one row per run in CSV and JSON."""

from __future__ import annotations

import argparse

from ..checkpoint_import import import_solver_defaults
from ..evaluate import EvalConfig, evaluate
from .common import add_dataclass_flags, config_from_args, run_cli

# Imported checkpoints' training solver. Not EvalConfig fields yet, so they reach load_any_model
# through import_solver_defaults; once EvalConfig has these fields (same names), config_from_args
# forwards them too and the bridge can go.
IMPORT_FLAGS = ("train_solver", "solver_pattern")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="nca-eval", description=__doc__)
    p.add_argument("models", nargs="+", help="model folders, model.json files, nca-train checkpoints or Noise-NCA .pt files")
    add_dataclass_flags(p, EvalConfig, skip=("models", *IMPORT_FLAGS))
    p.add_argument("--train-solver", default=None, help="training solver of imported checkpoints (files that record theirs keep it; default: --solver-pattern, else euler)")
    p.add_argument("--solver-pattern", default=None, help="read imported checkpoints' training solver from their file names, e.g. '{solver}_{index}' for rk4_3.pt")
    return p


def _main() -> None:
    args = parser().parse_args()
    with import_solver_defaults(args.train_solver, args.solver_pattern):
        rows = evaluate(config_from_args(EvalConfig, args, models=args.models))
    diverged = sum(r["diverged"] for r in rows)
    print(f"{len(rows)} runs, {diverged} diverged; results in {args.out}/results.csv and results.json")


def main() -> None:
    run_cli(_main)
