"""nca-training-summary: what the given models cost to train (nca_lab/training_summary.py):
training.csv and training.md in --out, one row per model and the totals per training solver."""

from __future__ import annotations

from ..training_summary import markdown, write_training_summary
from .common import Parser, check_output_dir, run_cli


def _main() -> None:
    p = Parser(prog="nca-training-summary", description=__doc__)
    p.add_argument("folders", nargs="+", help="model folders (holding model.json) or model.json files")
    p.add_argument("--out", required=True, help="output folder for training.csv and training.md")
    args = p.parse_args()
    out = check_output_dir(args.out, "--out")
    rows = write_training_summary(args.folders, out)
    print(markdown(rows))
    print(f"training.csv and training.md in {out}")


def main() -> None:
    run_cli(_main)
