"""`python -m nca_lab COMMAND ...`: the nca-* commands without installed entry points, for running
from source (PYTHONPATH=tools/train_py), as on a GPU machine with its own PyTorch."""

from __future__ import annotations

import importlib
import sys

COMMANDS = {
    "train": "train",
    "eval": "evaluate",
    "study": "study",
    "export": "export",
    "fixtures": "fixtures",
    "quality": "quality",
    "bench-train": "bench_train",
    "bench-eval": "bench_eval",
    "migrate": "migrate",
    "training-summary": "training_summary",
    "stiffness": "stiffness",
    "trajectories": "trajectories",
    "codegen": "codegen",
}


def main() -> None:
    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        print(f"usage: python -m nca_lab {{{','.join(COMMANDS)}}} [args...]", file=sys.stderr)
        sys.exit(2)
    name = sys.argv.pop(1)
    sys.argv[0] = f"nca-{name}"
    importlib.import_module(f"nca_lab.cli.{COMMANDS[name]}").main()


if __name__ == "__main__":
    main()
