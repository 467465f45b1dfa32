"""python -m nca_lab digest: record each model folder's field.onnx SHA-256 in its model.json
(files.onnx_sha256, docs/model-format.md), for folders exported before nca-export wrote it.

Idempotent and safe to rerun on folders that appear later: a folder whose digest is current is not
touched, and a field.onnx that is not exactly the graph of its model.json's weights is refused, never
blessed. Exit status 1 when any folder was refused (the others are still migrated)."""

from __future__ import annotations

import argparse
import sys

from ..model_format import record_onnx_digest
from .common import run_cli


def _main() -> None:
    p = argparse.ArgumentParser(prog="nca-digest", description=__doc__)
    p.add_argument("folders", nargs="+", help="model folders (holding model.json and field.onnx)")
    refused = 0
    for folder in p.parse_args().folders:
        try:
            print(f"{folder}: {record_onnx_digest(folder)}")
        except (ValueError, OSError) as e:  # ModelFormatError is a ValueError
            refused += 1
            print(f"{folder}: refused: {e}", file=sys.stderr)
    if refused:
        sys.exit(1)


def main() -> None:
    run_cli(_main)
