"""nca-bench-train: training speed per solver, grid size and number of models trained together
(K), for the optimised field (fast_field) and the straightforward autograd loop, as a table.

Each iteration is the real training step (rollout, VGG loss, backward, gradient normalisation,
Adam) at batch 4 per model with a fixed rollout of 20 steps, the mean of the protocol's 8..32;
the figure is the median over --iterations after one warm-up iteration. With K > 1 the K models
run as one batched computation (nca_lab/stack.py) and the table gives model-iterations per
second, the figure that says how fast a study's set of models trains. A benchmark, not a test:
it asserts nothing.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from ..device import DEVICES, configure_tf32, resolve_device
from ..images import load_target
from ..loss import TextureLoss
from ..model import NoiseNCA
from ..stack import ModelStack
from ..tableaux import get_tableau
from ..threads import configure_threads
from ..training_step import training_step
from ..vgg import VGGFeatures
from .common import run_cli

BATCH = 4
PAPER_ITERATIONS = 3000


class _ReferenceStack(ModelStack):
    """The baseline: one model's field through its plain autograd modules (model.field_reference)."""

    def field(self, s: torch.Tensor) -> torch.Tensor:
        return self.models[0].field_reference(s)


def time_iterations(size: int, solver: str, impl: str, k_models: int, iterations: int, image: str, rollout: int, device: torch.device) -> float:
    """Median seconds of one training iteration of k_models models trained together."""
    torch.manual_seed(0)
    models = [NoiseNCA() for _ in range(k_models)]
    for m in models:
        with torch.no_grad():
            m.w2.weight.normal_(0.0, 0.01)  # trained-like activity; zero W2 would skip nothing but looks odd
        m.to(device)
    vgg = VGGFeatures().to(device)
    loss_fns = [TextureLoss(load_target(image, size).to(device), vgg=vgg) for _ in models]
    opts = [torch.optim.Adam(m.parameters(), lr=1e-3) for m in models]
    stack = _ReferenceStack(models) if impl == "reference" else ModelStack(models, impl)
    tableau = get_tableau(solver)
    times = []
    for i in range(iterations + 1):
        x = torch.cat([m.seed(i * k_models + j, BATCH, size, size) for j, m in enumerate(models)])
        if device.type == "cuda":
            torch.cuda.synchronize()
        t0 = time.perf_counter()
        for opt in opts:
            opt.zero_grad(set_to_none=True)
        training_step(stack, loss_fns, x, tableau, 1.0, rollout, 1.0)
        for opt in opts:
            opt.step()
        if device.type == "cuda":
            torch.cuda.synchronize()
        if i > 0:  # the first iteration pays one-off allocation and kernel selection
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _main() -> None:
    p = argparse.ArgumentParser(prog="nca-bench-train", description=__doc__)
    p.add_argument("--sizes", type=int, nargs="+", default=[64, 128])
    p.add_argument("--solvers", nargs="+", default=["euler", "heun", "rk4"])
    p.add_argument("--models", type=int, nargs="+", default=[1], help="K values: models trained together (e.g. 1 4 20)")
    p.add_argument("--iterations", type=int, default=3, help="timed iterations per cell (median)")
    p.add_argument("--rollout", type=int, default=20, help="steps per rollout")
    p.add_argument("--image", default="data/textures/bubbly_0101.jpg")
    p.add_argument("--device", choices=DEVICES, default="auto", help="auto (CUDA when present), cpu or cuda")
    p.add_argument("--impls", nargs="+", choices=["fast", "autograd"], default=None, help="field implementations to time (default: the device's choice)")
    p.add_argument("--tf32", action="store_true", help="TF32 tensor cores on CUDA")
    p.add_argument("--no-baseline", action="store_true", help="skip the straightforward autograd loop (K = 1 rows)")
    p.add_argument("--project-paper", action="store_true", help="also print the paper's training set's time at the best K measured per solver (128 px rows)")
    args = p.parse_args()
    for s in args.solvers:
        get_tableau(s)
    if any(k < 1 for k in args.models) or any(s < 16 for s in args.sizes) or args.iterations < 1 or args.rollout < 1:
        raise ValueError("--models, --iterations and --rollout must be at least 1 and --sizes at least 16")
    device = resolve_device(args.device)
    configure_threads()
    configure_tf32(args.tf32)
    impls = args.impls or (["autograd"] if device.type == "cuda" else ["fast"])
    where = torch.cuda.get_device_name(device) if device.type == "cuda" else f"CPU, {torch.get_num_threads()} threads"
    print(f"torch {torch.__version__}, {where}{', TF32' if args.tf32 else ''}; batch {BATCH} per model, rollout {args.rollout} steps, median of {args.iterations}")
    print("| size | solver | K | field | s/iteration | model-it/s | baseline s/it | speed-up |\n|---|---|---|---|---|---|---|---|")
    rates: dict[tuple[int, str], float] = {}  # best model-iterations per second per (size, solver)
    for size in args.sizes:
        for solver in args.solvers:
            for k in args.models:
                for impl in impls:
                    t = time_iterations(size, solver, impl, k, args.iterations, args.image, args.rollout, device)
                    rates[size, solver] = max(rates.get((size, solver), 0.0), k / t)
                    base_cells = "- | -"
                    if k == 1 and not args.no_baseline:
                        base = time_iterations(size, solver, "reference", 1, args.iterations, args.image, args.rollout, device)
                        base_cells = f"{base:.3f} | {base / t:.2f}x"
                    print(f"| {size} | {solver} | {k} | {impl} | {t:.3f} | {k / t:.2f} | {base_cells} |", flush=True)
    if args.project_paper:
        _project_paper(rates)


def _project_paper(rates: dict[tuple[int, str], float]) -> None:
    """The seed paper's training set: 20 textures x (euler, heun, rk4) x 3000 iterations at 128 px."""
    missing = [s for s in ("euler", "heun", "rk4") if (128, s) not in rates]
    if missing:
        print(f"projection needs 128 px rows for euler, heun and rk4 (missing: {', '.join(missing)})")
        return
    seconds = {s: 20 * PAPER_ITERATIONS / rates[128, s] for s in ("euler", "heun", "rk4")}
    parts = ", ".join(f"{s} {t / 60:.1f} min" for s, t in seconds.items())
    print(f"projection, paper's training set (60 models x {PAPER_ITERATIONS} iterations, 128 px, rollouts of 20 steps on average): {sum(seconds.values()) / 60:.1f} min ({parts})")


def main() -> None:
    run_cli(_main)
