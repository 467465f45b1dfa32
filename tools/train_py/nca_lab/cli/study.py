"""nca-study: the whole study (train, evaluate, Tables II-VI, figures) from a preset, or the
tables alone from existing nca-eval results."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..study import PRESETS, run_study, tables_from_results
from .common import run_cli


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="nca-study", description=__doc__)
    p.add_argument("--preset", choices=sorted(PRESETS), default="quick", help="scale of the study (default: quick)")
    p.add_argument("--textures-dir", default="../shared/textures", help="folder of the texture images")
    p.add_argument("--out", default=None, help="output folder (default: runs/study-PRESET)")
    p.add_argument("--from-eval", default=None, help="skip training and evaluation: make the tables from this nca-eval output")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def _main() -> None:
    args = parser().parse_args()
    out = Path(args.out or f"runs/study-{args.preset}")
    if args.from_eval:
        tables_from_results(args.from_eval, out)
    else:
        res = run_study(args.preset, Path(args.textures_dir), out, progress=not args.no_progress)
        t = res["timings"]
        print(f"train {t['train_seconds']:.0f} s, eval {t['eval_seconds']:.0f} s, total {t['total_seconds']:.0f} s")
    print((out / "tables.md").read_text())
    print(f"tables (Markdown and CSV) and figures in {out}")


def main() -> None:
    run_cli(_main)
