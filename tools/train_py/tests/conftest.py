from __future__ import annotations

from pathlib import Path

import pytest
import torch

from nca_lab.threads import configure_threads

REPO = Path(__file__).resolve().parents[3]
TEXTURES = REPO / "data" / "textures"

configure_threads()

# A tiny real training run and a tiny evaluation: what the command-line tests run their CLIs with.
TRAIN_FLAGS = [
    "--iterations", "2", "--image-size", "32", "--seed-size", "32", "--pool-size", "4", "--batch-size", "2", "--reseed-every", "2",
    "--rollout-min", "2", "--rollout-max", "3", "--loss-samples", "64", "--checkpoint-every", "2", "--no-progress",
]  # fmt: skip
# Evaluation flags for a tiny nca-eval (one run, 16 px, Euler at dt 1, two time units).
TINY_EVAL = ["--horizon", "2", "--window", "1", "--loss-every", "1", "--runs", "1", "--size", "16", "--solvers", "euler", "--dts", "1", "--no-progress", "--device", "cpu"]


def cli_error(main, argv: list, monkeypatch, capsys) -> str:
    """Run a command in-process; it must exit 2 with exactly one line on stderr. Returns the line."""
    import sys

    monkeypatch.setattr(sys, "argv", ["prog", *map(str, argv)])
    with pytest.raises(SystemExit) as e:
        main()
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    return err


@pytest.fixture(scope="module")
def trained(textures_dir, tmp_path_factory) -> Path:
    """A real nca-train output folder (checkpoint.pt, its pool, export/), 2 iterations at 32 px."""
    import sys

    from nca_lab.cli import train as train_cli

    out = tmp_path_factory.mktemp("trained") / "run"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sys, "argv", ["nca-train", str(textures_dir / "bubbly_0101.jpg"), *TRAIN_FLAGS, "--out-dir", str(out)])
        train_cli.main()
    return out


@pytest.fixture(scope="session")
def textures_dir() -> Path:
    assert TEXTURES.is_dir(), f"{TEXTURES} missing: the benchmark textures are part of the repository"
    return TEXTURES


@pytest.fixture(scope="session")
def vgg():
    from nca_lab.vgg import VGGFeatures

    return VGGFeatures()


def active_model(seed: int = 0, scale: float = 0.02):
    """A NoiseNCA with small random non-zero W2 (the trained init is zero, which does nothing)."""
    from nca_lab.model import NoiseNCA

    torch.manual_seed(seed)
    m = NoiseNCA()
    with torch.no_grad():
        m.w2.weight.normal_(0.0, scale)
        m.w1.bias.normal_(0.0, 0.05)
    return m
