"""nca-bench-train: seconds per training iteration per solver and grid size, for the optimised
field (fast_field) and the straightforward autograd loop, printed as a table.

Each iteration is the real training step (rollout, VGG loss, backward, gradient normalisation,
Adam) at batch 4 with a fixed rollout of 20 steps, the mean of the protocol's 8..32; the figure is
the median over --iterations after one warm-up iteration. A benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from ..images import load_target
from ..loss import TextureLoss
from ..model import NoiseNCA
from ..solvers import get_tableau
from ..threads import configure_threads
from ..train import training_step
from .common import run_cli


def time_iterations(size: int, solver: str, fast: bool, iterations: int, image: str, rollout: int) -> float:
    torch.manual_seed(0)
    model = NoiseNCA()
    with torch.no_grad():
        model.w2.weight.normal_(0.0, 0.01)  # trained-like activity; zero W2 would skip nothing but looks odd
    model.use_fast_field = fast
    loss_fn = TextureLoss(load_target(image, size))
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    tableau = get_tableau(solver)
    times = []
    for i in range(iterations + 1):
        x = model.seed(i, 4, size, size)
        t0 = time.perf_counter()
        opt.zero_grad(set_to_none=True)
        training_step(model, loss_fn, x, tableau, 1.0, rollout, 1.0)
        opt.step()
        if i > 0:  # the first iteration pays one-off allocation and kernel selection
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _main() -> None:
    p = argparse.ArgumentParser(prog="nca-bench-train", description=__doc__)
    p.add_argument("--sizes", type=int, nargs="+", default=[64, 128])
    p.add_argument("--solvers", nargs="+", default=["euler", "heun", "rk4"])
    p.add_argument("--iterations", type=int, default=3, help="timed iterations per cell (median)")
    p.add_argument("--rollout", type=int, default=20, help="steps per rollout")
    p.add_argument("--image", default="../shared/textures/bubbly_0101.jpg")
    p.add_argument("--no-baseline", action="store_true", help="skip the straightforward autograd loop")
    args = p.parse_args()
    for s in args.solvers:
        get_tableau(s)
    configure_threads()
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, batch 4, rollout {args.rollout} steps, median of {args.iterations}")
    print(f"| size | solver | optimised s/it | baseline s/it | speed-up |\n|---|---|---|---|---|")
    for size in args.sizes:
        for solver in args.solvers:
            fast = time_iterations(size, solver, True, args.iterations, args.image, args.rollout)
            if args.no_baseline:
                print(f"| {size} | {solver} | {fast:.3f} | - | - |", flush=True)
                continue
            base = time_iterations(size, solver, False, args.iterations, args.image, args.rollout)
            print(f"| {size} | {solver} | {fast:.3f} | {base:.3f} | {base / fast:.2f}x |", flush=True)


def main() -> None:
    run_cli(_main)
