"""nca-fixtures: write the golden fixtures the TypeScript engines are tested against."""

from __future__ import annotations

import argparse

from ..fixtures import write_fixtures
from .common import run_cli


def _main() -> None:
    p = argparse.ArgumentParser(prog="nca-fixtures", description=__doc__)
    p.add_argument("--out", default="tests/fixtures", help="fixtures folder (default: tests/fixtures)")
    for path in write_fixtures(p.parse_args().out):
        print(f"wrote {path}")


def main() -> None:
    run_cli(_main)
