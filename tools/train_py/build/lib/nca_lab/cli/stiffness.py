"""nca-stiffness: the eigenvalues of each model's Jacobian at its grown texture, and the largest
step each fixed-step solver can take there without amplifying a mode the flow damps
(nca_lab/stiffness.py explains the method and its limits). stiffness.csv and stiffness.md in --out."""

from __future__ import annotations

from ..stiffness import StiffnessConfig, markdown, run_stiffness
from ..threads import configure_threads
from .common import Parser, add_dataclass_flags, check_output_dir, config_from_args, run_cli


def _main() -> None:
    p = Parser(prog="nca-stiffness", description=__doc__)
    p.add_argument("models", nargs="+", help="model folders, model.json files or checkpoints (their training solver must be recorded)")
    add_dataclass_flags(p, StiffnessConfig, skip=("models",))
    args = p.parse_args()
    check_output_dir(args.out, "--out")
    configure_threads()
    cfg = config_from_args(StiffnessConfig, args, models=args.models)
    print(markdown(run_stiffness(cfg), cfg))
    print(f"stiffness.csv and stiffness.md in {cfg.out}")


def main() -> None:
    run_cli(_main)
