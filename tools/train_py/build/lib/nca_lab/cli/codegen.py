"""nca-codegen: write the TypeScript runtime's generated constants (nca_lab/codegen.py) into the
repository at --repo, or with --check only say which are out of date (exit 1)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..codegen import GENERATED, stale, write_generated
from .common import Parser, run_cli


def _main() -> None:
    p = Parser(prog="nca-codegen", description=__doc__)
    p.add_argument("--repo", default=".", help="the repository root (default: the current folder)")
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 when a generated file is out of date")
    args = p.parse_args()
    repo = Path(args.repo)
    if not (repo / "src").is_dir():
        raise ValueError(f"--repo {repo} holds no src/ folder; give the repository root")
    if args.check:
        old = stale(repo)
        for path in old:
            print(f"out of date: {path} (run python -m nca_lab codegen)", file=sys.stderr)
        sys.exit(1 if old else 0)
    for path in write_generated(repo):
        print(f"wrote {path}")
    print(f"{len(GENERATED)} generated files current")


def main() -> None:
    run_cli(_main)
