import json
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from nca_lab.train import train
from nca_lab.train_config import TrainConfig


def tiny(textures_dir, tmp_path, **kw) -> TrainConfig:
    base = TrainConfig(
        image=str(textures_dir / "bubbly_0101.jpg"), out_dir=str(tmp_path / "run"), iterations=4, image_size=32, seed_size=32,
        pool_size=6, batch_size=2, reseed_every=2, rollout_min=2, rollout_max=4, loss_samples=64, checkpoint_every=2, progress=False,
    )
    return replace(base, **kw)


def test_training_changes_weights_and_writes_outputs(textures_dir, tmp_path):
    res = train(tiny(textures_dir, tmp_path, solver="heun"))
    out = tmp_path / "run"
    assert len(res.losses) == 4 and all(torch.isfinite(torch.tensor(res.losses)))
    assert res.model.w2.weight.abs().sum() > 0, "the zero-initialised W2 must have been trained"
    for f in ("checkpoint.pt", "pool-00000004.pt", "loss.png", "train_summary.json", "export/model.json", "export/field.onnx", "export/target.png"):
        assert (out / f).is_file(), f
    meta = json.loads((out / "export/model.json").read_text())["training"]
    assert meta["solver"] == "heun" and meta["iterations"] == 4 and meta["texture"] == "bubbly_0101.jpg"
    assert res.final_loss == meta["final_loss"], "the result reports the loss model.json records"


def test_training_is_seeded_and_reproducible(textures_dir, tmp_path):
    a = train(tiny(textures_dir, tmp_path / "a", export=False))
    b = train(tiny(textures_dir, tmp_path / "b", export=False, out_dir=str(tmp_path / "b" / "run")))
    assert a.losses == b.losses
    assert all(torch.equal(p, q) for p, q in zip(a.model.parameters(), b.model.parameters()))


def test_resume_continues_exactly(textures_dir, tmp_path):
    straight = train(tiny(textures_dir, tmp_path / "s", iterations=6, export=False, out_dir=str(tmp_path / "s")))
    cfg = tiny(textures_dir, tmp_path / "r", iterations=4, export=False, out_dir=str(tmp_path / "r"))
    train(cfg)  # stops after 4 (checkpoint at 4)
    resumed = train(replace(cfg, iterations=6), resume=True)
    assert resumed.losses == straight.losses
    assert all(torch.equal(p, q) for p, q in zip(resumed.model.parameters(), straight.model.parameters()))


def test_resume_without_the_pool_continues_and_says_so(textures_dir, tmp_path):
    cfg = tiny(textures_dir, tmp_path, iterations=2)
    train(cfg)
    (tmp_path / "run" / "pool-00000002.pt").unlink()  # only checkpoint.pt was carried to another machine
    with pytest.warns(UserWarning, match="fresh pool"):
        res = train(replace(cfg, iterations=4), resume=True)
    assert len(res.losses) == 4
    meta = json.loads((tmp_path / "run/export/model.json").read_text())["training"]
    assert meta["exact_resume"] is False and meta["iterations"] == 4


def test_resume_refuses_a_different_configuration(textures_dir, tmp_path):
    cfg = tiny(textures_dir, tmp_path, iterations=2, export=False)
    train(cfg)
    with pytest.raises(ValueError, match="different configuration"):
        train(replace(cfg, iterations=4, solver="rk4"), resume=True)


def test_resume_follows_a_moved_texture_by_its_bytes(textures_dir, tmp_path):
    cfg = tiny(textures_dir, tmp_path, iterations=2, export=False)
    train(cfg)
    moved = tmp_path / "elsewhere" / Path(cfg.image).name
    moved.parent.mkdir()
    shutil.copy(cfg.image, moved)
    res = train(replace(cfg, iterations=3, image=str(moved)), resume=True)  # the same image, moved
    assert len(res.losses) == 3
    other = tmp_path / "other.jpg"
    shutil.copy(textures_dir / "dotted_0201.jpg", other)
    with pytest.raises(ValueError, match=r"different configuration \(image\)"):
        train(replace(cfg, iterations=4, image=str(other)), resume=True)


def test_resume_without_checkpoint(textures_dir, tmp_path):
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        train(tiny(textures_dir, tmp_path), resume=True)


@pytest.mark.parametrize("change,match", [({"solver": "rk9"}, "unknown solver"), ({"dt": 0.0}, "dt"), ({"batch_size": 99}, "batch_size"), ({"rollout_min": 5, "rollout_max": 4}, "rollout")])
def test_bad_configuration_is_refused_before_work(textures_dir, tmp_path, change, match):
    with pytest.raises(ValueError, match=match):
        train(tiny(textures_dir, tmp_path, **change))


def _cli(*args):
    return subprocess.run([sys.executable, "-c", "from nca_lab.cli.train import main; main()", *args], capture_output=True, text=True)


def test_cli_bad_flag_and_bad_image_give_clear_errors(tmp_path):
    r = _cli(str(tmp_path / "x.png"), "--dt", "fast")
    assert r.returncode == 2 and "--dt" in r.stderr and "expected float" in r.stderr
    bad = tmp_path / "bad.png"
    bad.write_text("not an image")
    r = _cli(str(bad), "--out-dir", str(tmp_path / "o"), "--no-progress")
    assert r.returncode == 2 and "could not be read as an image" in r.stderr and "Traceback" not in r.stderr


def test_cli_help_lists_every_hyperparameter_with_its_default():
    r = _cli("--help")
    assert r.returncode == 0
    for flag in ("--solver", "--dt", "--iterations", "--pool-size", "--batch-size", "--reseed-every", "--rollout-min", "--lr", "--lr-milestones", "--lr-gamma", "--loss", "--resume"):
        assert flag in r.stdout, flag
    assert "(default: 3000)" in r.stdout


def test_cli_prints_the_final_loss_that_model_json_records(textures_dir, tmp_path):
    out = tmp_path / "o"
    r = _cli(str(textures_dir / "bubbly_0101.jpg"), "--out-dir", str(out), "--iterations", "2", "--image-size", "32", "--seed-size", "32",
             "--pool-size", "4", "--batch-size", "2", "--rollout-min", "2", "--rollout-max", "3", "--loss-samples", "64", "--no-progress")  # fmt: skip
    assert r.returncode == 0, r.stderr
    recorded = json.loads((out / "export/model.json").read_text())["training"]["final_loss"]
    assert f"final loss {recorded:.4f}" in r.stdout
