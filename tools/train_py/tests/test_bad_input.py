"""Bad input is refused before any work, as one line `error: ...` and exit 2, naming the problem;
it is never reported as a result (a broken model or a bad bound must not look like divergence)."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from nca_lab.cli import evaluate as eval_cli
from nca_lab.cli import study as study_cli
from nca_lab.safe_load import load_checkpoint
from nca_lab.train import TrainConfig, train

TINY_EVAL = ["--horizon", "2", "--window", "1", "--loss-every", "1", "--runs", "1", "--size", "16", "--solvers", "euler", "--dts", "1", "--no-progress", "--device", "cpu"]


def cli_error(main, argv: list[str], monkeypatch, capsys) -> str:
    """Run a command in-process; it must exit 2 with exactly one line on stderr. Returns the line."""
    monkeypatch.setattr(sys, "argv", ["prog", *map(str, argv)])
    with pytest.raises(SystemExit) as e:
        main()
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    return err


@pytest.fixture(scope="module")
def trained(textures_dir, tmp_path_factory) -> Path:
    """A real nca-train output folder (checkpoint.pt, export/), 2 iterations at 32 px."""
    out = tmp_path_factory.mktemp("trained") / "run"
    cfg = TrainConfig(
        image=str(textures_dir / "bubbly_0101.jpg"), out_dir=str(out), iterations=2, image_size=32, seed_size=32, pool_size=4,
        batch_size=2, reseed_every=2, rollout_min=2, rollout_max=3, loss_samples=64, checkpoint_every=2, progress=False,
    )  # fmt: skip
    train(cfg)
    return out


def mutated_checkpoint(trained: Path, tmp_path: Path, change) -> Path:
    state = load_checkpoint(trained / "checkpoint.pt")
    change(state)
    path = tmp_path / "checkpoint.pt"
    torch.save(state, path)
    return path


def _nan_weight(state):
    state["model"]["w2.weight"][0, 0] = float("nan")


def _inf_bias(state):
    state["model"]["w1.bias"][3] = float("inf")


@pytest.mark.parametrize("change", [_nan_weight, _inf_bias], ids=["nan", "inf"])
def test_non_finite_weights_are_refused_not_reported_as_divergence(trained, tmp_path, textures_dir, monkeypatch, capsys, change):
    ckpt = mutated_checkpoint(trained, tmp_path, change)
    args = [ckpt, *TINY_EVAL, "--textures-dir", textures_dir, "--out", tmp_path / "eval"]
    assert "non-finite weights" in cli_error(eval_cli.main, args, monkeypatch, capsys)
    assert not (tmp_path / "eval" / "results.json").exists()
    state = {k: v.clone() for k, v in load_checkpoint(trained / "checkpoint.pt")["model"].items()}
    change({"model": state})
    torch.save({**state, "noise_level": torch.tensor([0.15])}, tmp_path / "official.pt")  # a Noise-NCA state dict
    args = [tmp_path / "official.pt", *TINY_EVAL, "--textures-dir", textures_dir, "--texture", "bubbly_0101.jpg", "--out", tmp_path / "eval2"]
    assert "non-finite" in cli_error(eval_cli.main, args, monkeypatch, capsys)
    args = ["--models", ckpt, "--textures-dir", textures_dir, "--out", tmp_path / "study", "--no-progress", "--device", "cpu"]
    assert "non-finite weights" in cli_error(study_cli.main, args, monkeypatch, capsys)


@pytest.mark.parametrize(
    "flags,match",
    [
        (["--divergence-bound", "-1"], "divergence_bound must be a positive finite number, got -1.0"),
        (["--divergence-bound", "0"], "divergence_bound"),
        (["--divergence-bound", "nan"], "divergence_bound must be a positive finite number, got nan"),
        (["--divergence-bound", "inf"], "divergence_bound"),
        (["--noise-level", "nan"], "noise_level must be a finite number in \\(0, 100\\], got nan"),
        (["--noise-level", "0"], "noise_level"),
        (["--noise-level", "-1"], "noise_level"),
        (["--noise-level", "1000"], "noise_level"),
        (["--noise-level", "inf"], "noise_level"),
    ],
)
def test_bad_bounds_and_noise_levels_are_refused(trained, tmp_path, textures_dir, monkeypatch, capsys, flags, match):
    import re

    args = [trained / "export", *TINY_EVAL, "--textures-dir", textures_dir, "--out", tmp_path / "eval", *flags]
    assert re.search(match, cli_error(eval_cli.main, args, monkeypatch, capsys))
    assert not (tmp_path / "eval").exists(), "refused before any work"
    if flags[0] == "--noise-level":  # nca-study takes --noise-level with --models (its bound comes from the preset)
        args = ["--models", trained / "export", "--textures-dir", textures_dir, "--out", tmp_path / "study", "--no-progress", *flags]
        assert re.search(match, cli_error(study_cli.main, args, monkeypatch, capsys))
        assert not (tmp_path / "study").exists()


def test_a_good_model_still_evaluates(trained, tmp_path, textures_dir, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["nca-eval", str(trained / "checkpoint.pt"), *TINY_EVAL, "--textures-dir", str(textures_dir), "--out", str(tmp_path / "e")])
    eval_cli.main()
    assert "1 runs, 0 diverged" in capsys.readouterr().out


def test_training_refuses_a_model_outside_the_loader_limits(textures_dir, tmp_path):
    base = TrainConfig(image=str(textures_dir / "bubbly_0101.jpg"), out_dir=str(tmp_path / "r"), progress=False)
    for change, match in [({"channels": 2}, "channels"), ({"channels": 65}, "channels"), ({"hidden": 1025}, "hidden"), ({"noise_level": 0.0}, "noise_level"), ({"noise_level": float("nan")}, "noise_level")]:
        with pytest.raises(ValueError, match=match):
            train(replace(base, **change))
