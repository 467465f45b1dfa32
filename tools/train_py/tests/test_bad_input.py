"""Bad input is refused before any work, as one line `error: ...` and exit 2, naming the problem;
it is never reported as a result (a broken model or a bad bound must not look like divergence)."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from nca_lab.cli import evaluate as eval_cli
from nca_lab.cli import export as export_cli
from nca_lab.cli import quality as quality_cli
from nca_lab.cli import study as study_cli
from nca_lab.cli import train as train_cli
from nca_lab.safe_load import load_checkpoint
from nca_lab.train import train
from nca_lab.train_config import TrainConfig
from conftest import TINY_EVAL, TRAIN_FLAGS, cli_error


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


# --- every CLI error is one line and exit 2 ----------------------------------


def _huge_png(path: Path) -> Path:
    """A 100-byte PNG whose header claims 20000 x 20000 pixels."""
    import struct
    import zlib

    chunk = lambda kind, data: struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))  # noqa: E731
    header = struct.pack(">IIBBBBB", 20000, 20000, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b""))
    return path


TRAIN_CASES = [
    (["--rollout-max", "inf"], "rollout_max"),
    (["--rollout-max", "1e7"], "at most 1024 solver steps"),
    (["--rollout-min", "nan"], "rollout_min"),
    (["--loss-samples", "0"], "loss_samples must be an integer in \\[1,"),
    (["--seed-size", "8"], "seed_size must be an integer in \\[16,"),
    (["--seed-size", "100000"], "seed_size"),
    (["--image-size", "8"], "image_size"),
    (["--channels", "2"], "channels must be an integer in \\[3, 64\\]"),
    (["--channels", "65"], "channels"),
    (["--hidden", "1025"], "hidden"),
    (["--noise-level", "nan"], "noise_level"),
    (["--dt", "inf"], "dt must be a finite number"),
    (["--lr", "nan"], "lr must be"),
    (["--lr-gamma", "-1"], "lr_gamma"),
    (["--overflow-weight", "inf"], "overflow_weight"),
    (["--pool-size", "100000000"], "pool_size"),
    (["--pool-size", "65536", "--seed-size", "1024"], "cells"),
    (["--iterations", "0"], "iterations"),
    (["--iterations", "1e3"], "argument --iterations: expected int"),
    (["--seed", "-1"], "seed must be an integer in \\[0,"),
    (["--lr-milestones", "-5"], "lr_milestones"),
    (["--loss", "l2"], "unknown loss"),
    (["--solver", "rk9"], "unknown solver"),
    (["--bogus-flag", "1"], "unrecognized arguments"),
]


@pytest.mark.parametrize("flags,match", TRAIN_CASES, ids=[" ".join(f) for f, _ in TRAIN_CASES])
def test_train_flags_are_capped_before_work(textures_dir, tmp_path, monkeypatch, capsys, flags, match):
    import re

    out = tmp_path / "run"
    err = cli_error(train_cli.main, [textures_dir / "bubbly_0101.jpg", *TRAIN_FLAGS, "--out-dir", out, *flags], monkeypatch, capsys)
    assert re.search(match, err), err
    assert not out.exists(), "refused before anything was written"


def test_images_over_the_pixel_cap_are_refused_from_their_header(tmp_path, monkeypatch, capsys):
    from nca_lab.images import MAX_PIXELS, load_target

    huge = _huge_png(tmp_path / "huge.png")
    assert huge.stat().st_size < 200
    err = cli_error(train_cli.main, [huge, *TRAIN_FLAGS, "--out-dir", tmp_path / "run"], monkeypatch, capsys)
    assert f"more than {MAX_PIXELS} pixels" in err and not (tmp_path / "run").exists()
    from PIL import Image

    Image.new("RGB", (4097, 4096)).save(tmp_path / "big.png")  # real pixels, just over the cap
    with pytest.raises(ValueError, match="4097x4096, more than"):
        load_target(tmp_path / "big.png")


def test_output_paths_are_checked_before_work(trained, tmp_path, textures_dir, monkeypatch, capsys):
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    image = textures_dir / "bubbly_0101.jpg"
    for out, match in [(a_file, "is a file, not a folder"), (a_file / "sub", "cannot be made: .* is a file")]:
        import re

        cases = [
            (train_cli.main, [image, *TRAIN_FLAGS, "--out-dir", out]),
            (eval_cli.main, [trained / "export", *TINY_EVAL, "--textures-dir", textures_dir, "--out", out]),
            (study_cli.main, ["--models", trained / "export", "--out", out]),
            (export_cli.main, [trained / "checkpoint.pt", "--out", out]),
            (quality_cli.main, [trained / "export", "--out", out, "--textures-dir", textures_dir]),
        ]
        for main, argv in cases:
            assert re.search(match, cli_error(main, argv, monkeypatch, capsys)), main.__module__
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


def _unknown_key(state):
    state["config"]["learning_rate"] = 0.1


def _missing_setting(state):
    del state["config"]["solver"]


def _missing_entry(state):
    del state["texture_losses"]


def _wrong_shapes(state):
    state["model"]["w1.weight"] = state["model"]["w1.weight"][:, :40]


def _damaged_rng(state):
    state["rng"]["torch"] = torch.zeros(3, dtype=torch.uint8)


def _not_a_dict(state):
    state["model"] = [1, 2, 3]


CHECKPOINT_CASES = [
    (_unknown_key, "unknown settings learning_rate"),
    (_missing_setting, "lacks solver"),
    (_missing_entry, "lacks texture_losses"),
    (_wrong_shapes, "w1.weight is \\[96, 40, 1, 1\\], not \\[96, 48, 1, 1\\]"),
    (_not_a_dict, "not a state dict"),
]


@pytest.mark.parametrize("change,match", CHECKPOINT_CASES, ids=[c.__name__.strip("_") for c, _ in CHECKPOINT_CASES])
def test_damaged_checkpoints_are_one_line_errors_everywhere(trained, tmp_path, textures_dir, monkeypatch, capsys, change, match):
    import re

    ckpt = mutated_checkpoint(trained, tmp_path, change)
    for main, argv in [
        (eval_cli.main, [ckpt, *TINY_EVAL, "--textures-dir", textures_dir, "--out", tmp_path / "eval"]),
        (export_cli.main, [ckpt, "--out", tmp_path / "export"]),
        (train_cli.main, [textures_dir / "bubbly_0101.jpg", *TRAIN_FLAGS, "--iterations", "4", "--out-dir", tmp_path, "--resume"]),
    ]:
        err = cli_error(main, argv, monkeypatch, capsys)
        assert re.search(match, err) and "checkpoint.pt" in err, err
    assert not (tmp_path / "export").exists()


def test_a_damaged_rng_state_stops_the_resume(trained, tmp_path, textures_dir, monkeypatch, capsys):
    mutated_checkpoint(trained, tmp_path, _damaged_rng)
    argv = [textures_dir / "bubbly_0101.jpg", *TRAIN_FLAGS, "--iterations", "4", "--out-dir", tmp_path, "--resume"]
    assert "is damaged" in cli_error(train_cli.main, argv, monkeypatch, capsys)


EVAL_CASES = [
    (["--horizon", "inf"], "horizon"),
    (["--horizon", "1e9", "--window", "1"], "at most 1000000"),
    (["--dts", "1e-9"], "at most 1000000"),
    (["--size", "100000"], "size"),
    (["--size", "8"], "size"),
    (["--runs", "100000"], "runs"),
    (["--loss-every", "nan"], "loss_every"),
    (["--window", "nan"], "window"),
    (["--seed", "-1"], "seed"),
    (["--solvers", "rk9"], "unknown solver"),
    (["--field-impl", "gpu"], "field implementation"),
    (["--batch-cells", "0"], "batch_cells"),
]


@pytest.mark.parametrize("flags,match", EVAL_CASES, ids=[" ".join(f) for f, _ in EVAL_CASES])
def test_eval_flags_are_capped_before_work(trained, tmp_path, textures_dir, monkeypatch, capsys, flags, match):
    args = [trained / "export", *TINY_EVAL, "--textures-dir", textures_dir, "--out", tmp_path / "eval", *flags]
    assert match in cli_error(eval_cli.main, args, monkeypatch, capsys)
    assert not (tmp_path / "eval").exists()


@pytest.mark.parametrize(
    "text,match",
    [('{"version": 1}', 'no "models" list'), ("[1, 2]", "not a version 1 manifest"), ("{", "not valid JSON"), ('{"version": 1, "models": [{"path": "x"}]}', "with an \"id\"")],
)
def test_a_bad_manifest_is_refused_before_the_model_is_written(trained, tmp_path, monkeypatch, capsys, text, match):
    manifest = tmp_path / "manifest.json"
    manifest.write_text(text)
    err = cli_error(export_cli.main, [trained / "export", "--out", tmp_path / "m", "--manifest", manifest], monkeypatch, capsys)
    assert match in err and str(manifest) in err
    assert not (tmp_path / "m").exists() and manifest.read_text() == text


def test_quality_and_study_inputs(trained, tmp_path, textures_dir, monkeypatch, capsys):
    (tmp_path / "manifest.json").write_text('{"version": 1}')
    q = [trained / "export", "--out", tmp_path / "q", "--textures-dir", textures_dir]
    assert "'models' list" in cli_error(quality_cli.main, ["--manifest", tmp_path / "manifest.json", "--out", tmp_path / "q", "--textures-dir", textures_dir], monkeypatch, capsys)
    assert "at most 1000000" in cli_error(quality_cli.main, [*q, "--horizon", "1e9"], monkeypatch, capsys)
    assert "size must be in [16, 1024]" in cli_error(quality_cli.main, [*q, "--size", "5000"], monkeypatch, capsys)
    assert "divergence_bound" in cli_error(quality_cli.main, [*q, "--divergence-bound", "nan"], monkeypatch, capsys)
    (tmp_path / "results.json").write_text("{")
    assert "not an nca-eval results file" in cli_error(study_cli.main, ["--from-eval", tmp_path / "results.json", "--out", tmp_path / "s"], monkeypatch, capsys)
    (tmp_path / "other.csv").write_text("a,b\n1,2\n")
    assert "its header lacks" in cli_error(study_cli.main, ["--from-eval", tmp_path / "other.csv", "--out", tmp_path / "s"], monkeypatch, capsys)
    header = "model,texture,train_solver,train_dt,test_solver,dt,run,seed,steps,diverged,diverged_time,score,max_abs"
    (tmp_path / "bad.csv").write_text(f"{header}\nm,t,euler,1.0,euler,1.0,zero,7,10,False,,1.0,1.0\n")
    assert "line 2" in cli_error(study_cli.main, ["--from-eval", tmp_path / "bad.csv", "--out", tmp_path / "s"], monkeypatch, capsys)
    assert "--workers" in cli_error(study_cli.main, ["--models", trained / "export", "--workers", "0", "--out", tmp_path / "s"], monkeypatch, capsys)
    for seconds in ("0", "nan", "1e9"):
        assert "--scheduler-timeout must be between" in cli_error(study_cli.main, ["--scheduler-timeout", seconds, "--out", tmp_path / "s"], monkeypatch, capsys)
    assert not (tmp_path / "q").exists() and not (tmp_path / "s").exists()
