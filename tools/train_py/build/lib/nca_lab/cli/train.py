"""nca-train: train one Noise-NCA on one texture with any solver."""

from __future__ import annotations

import argparse

from ..train import train
from ..train_config import TrainConfig
from ..output_lock import exclusive_output
from .common import Parser, add_dataclass_flags, check_output_dir, config_from_args, run_cli


def parser() -> argparse.ArgumentParser:
    p = Parser(prog="nca-train", description=__doc__)
    p.add_argument("image", help="target texture image (any RGB image Pillow reads)")
    add_dataclass_flags(p, TrainConfig, skip=("image",))
    p.add_argument("--resume", action="store_true", help="continue from out_dir/checkpoint.pt exactly where it stopped")
    return p


def _main() -> None:
    args = parser().parse_args()
    cfg = config_from_args(TrainConfig, args, image=args.image)
    check_output_dir(cfg.out_dir, "--out-dir")
    with exclusive_output(cfg.out_dir, "--out-dir"):
        result = train(cfg, resume=args.resume)
    n = len(result.losses)
    # The figure model.json records (a mean over the last iterations' texture losses), not the
    # last iteration's noisy total, so the log and the metadata agree.
    final = "-" if result.final_loss is None else f"{result.final_loss:.4f}"
    print(f"trained {n} iterations in {result.seconds:.1f} s ({result.seconds / max(n, 1):.3f} s/it); final loss {final}")
    print(f"outputs in {result.out_dir} (checkpoint.pt, loss.png, export/)")


def main() -> None:
    run_cli(_main)
