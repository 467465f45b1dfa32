"""python -m nca_lab migrate: bring model folders written by an older nca-export up to the current
format (docs/model-format.md, "Versioning"; nca_lab/migrate.py): record files.onnx_sha256 where it is
missing, and rebuild a field.onnx of before the angle input from model.json's weights.

Idempotent and safe to rerun on folders that appear later: a current folder is not touched, and a
field.onnx that is neither the current nor the pre-angle graph of its model.json's weights is refused,
never blessed. One line per folder; exit status 1 when any folder was refused (the others are still
migrated)."""

from __future__ import annotations

import argparse
import sys

from ..migrate import migrate_model_folder
from .common import run_cli


def _main() -> None:
    p = argparse.ArgumentParser(prog="nca-migrate", description=__doc__)
    p.add_argument("folders", nargs="+", help="model folders (holding model.json and field.onnx)")
    refused = 0
    for folder in p.parse_args().folders:
        try:
            print(f"{folder}: {migrate_model_folder(folder)}")
        except (ValueError, OSError) as e:  # ModelFormatError is a ValueError
            refused += 1
            print(f"{folder}: refused: {e}", file=sys.stderr)
    if refused:
        sys.exit(1)


def main() -> None:
    run_cli(_main)
