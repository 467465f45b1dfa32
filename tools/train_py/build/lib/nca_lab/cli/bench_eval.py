"""nca-bench-eval: evaluation speed, all models batched against one model at a time.

The study's evaluation grid at a reduced size (default: the issue's yardstick, 60 models x 3 test
solvers at dt 1, a 48 px grid, 1 run, 1000 time units): once with every model of a point in one
batched rollout (eval_runners.run_points over a ModelStack), once model by model, and the ratio. The
models are the shipped ones (public/models/*/model.json), repeated to the count asked for, so
divergence and early stops are those of trained models. Both ways give the same scores (the
table prints the largest difference). A benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace
from pathlib import Path

import torch

from ..checkpoint_import import load_any_model
from ..device import DEVICES, resolve_device
from ..eval_config import EvalConfig
from ..eval_models import resolve_target
from ..eval_runners import run_points
from ..images import load_target
from ..loss import TextureLoss
from ..stack import ModelStack
from ..threads import configure_threads
from ..vgg import VGGFeatures
from .common import run_cli


def _time(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def _main() -> None:
    p = argparse.ArgumentParser(prog="nca-bench-eval", description=__doc__)
    p.add_argument("--models-dir", default="public/models", help="folder of model folders (default: public/models)")
    p.add_argument("--count", type=int, default=60, help="models in the grid (the shipped ones, repeated)")
    p.add_argument("--solvers", nargs="+", default=["euler", "heun", "rk4"])
    p.add_argument("--dt", type=float, default=1.0)
    p.add_argument("--size", type=int, default=48)
    p.add_argument("--runs", type=int, default=1)
    p.add_argument("--horizon", type=float, default=1000.0)
    p.add_argument("--textures-dir", default="data/textures")
    p.add_argument("--device", choices=DEVICES, default="auto")
    args = p.parse_args()
    if args.count < 1 or args.runs < 1 or args.size < 16 or not (args.horizon > 0 and math.isfinite(args.horizon)):
        raise ValueError("--count and --runs must be at least 1, --size at least 16, --horizon positive")
    paths = sorted(str(m.parent) for m in Path(args.models_dir).glob("*/model.json"))
    if not paths:
        raise FileNotFoundError(f"no model folders (*/model.json) in {args.models_dir}")
    device = resolve_device(args.device)
    configure_threads()
    cfg = EvalConfig(textures_dir=args.textures_dir, horizon=args.horizon, window=min(300.0, args.horizon), runs=args.runs, size=args.size, device=args.device, progress=False)
    vgg = VGGFeatures().to(device)
    models, loss_fns = [], []
    for i in range(args.count):
        model, meta = load_any_model(paths[i % len(paths)], device=device)
        models.append(model.eval())
        loss_fns.append(TextureLoss(load_target(resolve_target(meta, cfg, paths[i % len(paths)]), args.size).to(device), vgg=vgg))
    where = torch.cuda.get_device_name(device) if device.type == "cuda" else f"CPU, {torch.get_num_threads()} threads"
    print(f"torch {torch.__version__}, {where}; {args.count} models ({len(paths)} shipped, repeated), {args.size} px, {args.runs} run(s), {args.horizon:g} time units, dt {args.dt:g}")
    print("| test solver | batched s | one at a time s | speed-up | max score difference |\n|---|---|---|---|---|")
    warm = replace(cfg, horizon=2.0, window=2.0, loss_every=1.0)  # one-off kernel selection and allocation, not timed
    run_points(ModelStack(models), loss_fns, args.solvers[0], args.dt, warm)
    run_points(ModelStack(models[:1]), loss_fns[:1], args.solvers[0], args.dt, warm)
    totals = [0.0, 0.0]
    for solver in args.solvers:
        t_batch, batched = _time(lambda: run_points(ModelStack(models), loss_fns, solver, args.dt, cfg))
        t_one, alone = _time(lambda: [run_points(ModelStack([m]), [f], solver, args.dt, cfg)[0] for m, f in zip(models, loss_fns)])
        diffs = [abs(a - b) for x, y in zip(batched, alone) for a, b in zip(x.scores, y.scores) if not (math.isnan(a) or math.isnan(b))]
        totals[0] += t_batch
        totals[1] += t_one
        print(f"| {solver} | {t_batch:.1f} | {t_one:.1f} | {t_one / t_batch:.2f}x | {max(diffs, default=0.0):.2e} |", flush=True)
    print(f"| all | {totals[0]:.1f} | {totals[1]:.1f} | {totals[1] / totals[0]:.2f}x | |")


def main() -> None:
    run_cli(_main)
