"""nca-trajectories: how far each model's runs lie apart under the test integrators, against a
reference integrator, from the same seeded states (nca_lab/trajectories.py): trajectories.csv
in --out, one row per model, setting and sample time. Resumable: each finished model is cached
in --out/partial by its weights and the settings, so a rerun computes only what is missing."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from tqdm import tqdm

from ..atomic_file import write_atomic, write_csv
from ..checkpoint_import import load_any_model
from ..eval_cache import weights_digest
from ..eval_models import model_label
from ..threads import configure_threads
from ..trajectories import TRAJECTORY_COLUMNS, VALIDATION_REFERENCE, VALIDATION_SETTINGS, compare_to_reference, parse_setting
from .common import Parser, check_output_dir, run_cli



def _main() -> None:
    p = Parser(prog="nca-trajectories", description=__doc__)
    p.add_argument("models", nargs="+", help="model folders (holding model.json), model.json files or checkpoints")
    p.add_argument("--out", required=True, help="output folder for trajectories.csv (and its cache, partial/)")
    p.add_argument("--settings", nargs="+", type=parse_setting, default=VALIDATION_SETTINGS, metavar="SETTING",
                   help="SOLVER:DT or SOLVER:RTOL:ATOL each (default: the reference validation's dopri5 at 1e-3/1e-4/1e-5, bs3 at 1e-4, rk4 at 0.1 and 0.05)")
    p.add_argument("--reference", type=parse_setting, default=VALIDATION_REFERENCE, metavar="SETTING", help="what every setting is measured against (default: dopri5:1e-5:1e-8)")
    p.add_argument("--until", type=float, default=50.0, help="time units integrated (default: 50)")
    p.add_argument("--every", type=float, default=1.0, help="time units between samples (default: 1)")
    p.add_argument("--runs", type=int, default=4, help="runs per model, seeds --seed .. --seed + runs - 1 (default: 4)")
    p.add_argument("--size", type=int, default=64, help="grid side (default: 64)")
    p.add_argument("--seed", type=int, default=7, help="first seed (default: 7, the zoo study's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args()
    if not (0 < args.every <= args.until and args.until / args.every <= 10_000):
        raise ValueError(f"need 0 < --every <= --until and at most 10000 samples, got --every {args.every}, --until {args.until}")
    if not (1 <= args.runs <= 64 and 16 <= args.size <= 1024):
        raise ValueError(f"need 1 <= --runs <= 64 and 16 <= --size <= 1024, got {args.runs}, {args.size}")
    out = check_output_dir(args.out, "--out")
    configure_threads()
    settings = {"settings": [asdict(s) for s in args.settings], "reference": asdict(args.reference),
                "until": args.until, "every": args.every, "runs": args.runs, "size": args.size, "seed": args.seed}  # fmt: skip
    (out / "partial").mkdir(parents=True, exist_ok=True)
    rows = []
    for path in tqdm(args.models, disable=args.no_progress, desc="models"):
        model, meta = load_any_model(path)
        label = model_label(path)
        key = {"weights": weights_digest(model), **settings}
        partial = out / "partial" / f"{label}.json"
        cached = json.loads(partial.read_text()) if partial.exists() else None
        if cached is None or cached.get("key") != key:
            found = compare_to_reference(model, args.settings, args.reference, args.seed, args.runs, args.size, args.until, args.every)
            cached = {"key": key, "rows": found}
            write_atomic(partial, json.dumps(cached))
        texture = Path(meta.get("texture") or label).stem
        rows += [{"model": label, "texture": texture, "train_solver": meta.get("solver"), **r} for r in cached["rows"]]
    write_csv(out / "trajectories.csv", rows, TRAJECTORY_COLUMNS)
    print(f"{len(args.models)} models, {len(args.settings)} settings against {args.reference.label}: {out / 'trajectories.csv'}")


def main() -> None:
    run_cli(_main)
