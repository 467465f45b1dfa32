"""nca-eval: every model x test solver x dt, N runs each; one row per run in CSV and JSON."""

from __future__ import annotations

import argparse

from ..eval_config import EvalConfig
from ..evaluate import evaluate
from ..output_lock import exclusive_output
from .common import Parser, add_dataclass_flags, check_output_dir, config_from_args, run_cli


def parser() -> argparse.ArgumentParser:
    p = Parser(prog="nca-eval", description=__doc__)
    p.add_argument("models", nargs="+", help="model folders, model.json files, nca-train checkpoints or Noise-NCA .pt files")
    add_dataclass_flags(p, EvalConfig, skip=("models",))
    return p


def _main() -> None:
    args = parser().parse_args()
    check_output_dir(args.out, "--out")
    cfg = config_from_args(EvalConfig, args, models=args.models)
    with exclusive_output(args.out, "--out"):
        rows = evaluate(cfg)
    diverged = sum(r["diverged"] for r in rows)
    print(f"{len(rows)} runs, {diverged} diverged; results in {args.out}/results.csv and results.json")


def main() -> None:
    run_cli(_main)
