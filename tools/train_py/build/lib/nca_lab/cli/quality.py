"""nca-quality: does every shipped model grow its texture? Each model grown from its seeded noise
with its training solver, scored against its target next to two references (the noise it starts
from, the target against itself); pass/fail per model in quality.csv and quality.md, and one
contact_sheet.png of targets and grown textures. With --strict it is a gate: exit 1, naming the
failing models, when any model fails."""

from __future__ import annotations

import argparse
import sys

from ..quality import QualityConfig, run_quality
from .common import Parser, add_dataclass_flags, check_output_dir, config_from_args, run_cli


def parser() -> argparse.ArgumentParser:
    p = Parser(prog="nca-quality", description=__doc__)
    p.add_argument("models", nargs="*", help="model folders, model.json files or checkpoints (or --manifest)")
    add_dataclass_flags(p, QualityConfig, skip=("models",))
    p.add_argument("--strict", action="store_true", help="exit 1 when any model fails, naming it (for scripts that must stop on a bad model)")
    return p


def _main() -> None:
    args = parser().parse_args()
    check_output_dir(args.out, "--out")
    rows = run_quality(config_from_args(QualityConfig, args, models=args.models))
    failed = [r["model"] for r in rows if r["verdict"] != "pass"]
    summary = f"{len(rows)} models, {len(rows) - len(failed)} pass" + (f", {len(failed)} fail: {', '.join(failed)}" if failed else "")
    print(f"{summary}; {args.out}/quality.md, quality.csv, contact_sheet.png")
    if args.strict and failed:
        print(f"nca-quality: {len(failed)} of {len(rows)} models fail the quality gate (--strict): {', '.join(failed)}", file=sys.stderr)
        sys.exit(1)


def main() -> None:
    run_cli(_main)
