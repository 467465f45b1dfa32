import csv
import json
import math
import sys

import pytest
from PIL import Image

from nca_lab.cli import quality as quality_cli
from nca_lab.model import NoiseNCA
from nca_lab.model_format import export_model_folder
from nca_lab.quality import QualityConfig, model_paths, run_quality
from conftest import active_model


def _export(tmp_path, model, name, texture="bubbly_0101.jpg", solver="euler", image_size=None):
    training = {"source": "test", "texture": texture, "solver": solver, "dt": 1.0, "iterations": 7, "final_loss": 0.5}
    if image_size is not None:
        training["image_size"] = image_size
    return str(export_model_folder(model, tmp_path / name, training).parent)


def _cfg(tmp_path, textures_dir, models, **kw):
    base = dict(models=models, textures_dir=str(textures_dir), out=str(tmp_path / "quality"), horizon=4.0, window=2.0, loss_every=1.0, runs=1, size=32, progress=False)
    base.update(kw)
    return QualityConfig(**base)


def test_outputs_references_and_verdicts(tmp_path, textures_dir):
    still = _export(tmp_path, NoiseNCA(), "still", image_size=32)  # zero field: stays at its seed noise
    wild = _export(tmp_path, active_model(scale=3.0), "wild", texture="banded_0037.jpg", solver="rk4", image_size=48)
    rows = run_quality(_cfg(tmp_path, textures_dir, [still, wild], size=None))
    by = {r["model"]: r for r in rows}
    assert [r["model"] for r in rows] == ["still", "wild"]
    assert (by["still"]["size"], by["wild"]["size"]) == (32, 48), "default grid: the training image_size"
    for r in rows:  # at 32 px the loss takes every feature vector (<= 1024), so the target scores ~0 against itself
        assert -1e-4 < r["target_self"] < 0.2 * r["noise_baseline"] and r["noise_baseline"] > 1, r
    s = by["still"]
    assert not s["diverged"] and math.isclose(s["ratio"], 1.0, abs_tol=0.1) and s["verdict"] == "fail"
    w = by["wild"]
    assert w["diverged"] and w["diverged_runs"] == 1 and math.isnan(w["grown_loss"]) and w["verdict"] == "fail"
    assert (w["train_solver"], w["iterations"], w["final_loss"]) == ("rk4", 7, 0.5)
    out = tmp_path / "quality"
    table = list(csv.DictReader(open(out / "quality.csv")))
    assert [t["model"] for t in table] == ["still", "wild"] and table[1]["grown_loss"] == "" and table[1]["diverged"] == "True"
    md = (out / "quality.md").read_text()
    assert "| model | texture | training solver |" in md and "| wild | banded_0037 | rk4 | 48 |" in md and "yes (1/1)" in md
    with Image.open(out / "contact_sheet.png") as im:
        assert im.width > 2 * 128 and im.height > 128
    assert (out / "contact_sheet.png").stat().st_size < 2_000_000


def test_manifest_lists_models_once(tmp_path):
    a = _export(tmp_path, NoiseNCA(), "a")
    (tmp_path / "manifest.json").write_text(json.dumps({"version": 1, "models": [{"id": "a", "path": "a/model.json"}]}))
    cfg = QualityConfig(models=[str(tmp_path / "a/model.json")], manifest=str(tmp_path / "manifest.json"))
    assert model_paths(cfg) == [str(tmp_path / "a/model.json")]
    assert model_paths(QualityConfig(models=[a])) == [a]


def test_bad_input(tmp_path, textures_dir):
    good = _export(tmp_path, NoiseNCA(), "good")
    with pytest.raises(ValueError, match="does not exist"):
        run_quality(_cfg(tmp_path, textures_dir, [str(tmp_path / "missing")]))
    with pytest.raises(FileNotFoundError, match="no_such_texture.jpg"):
        run_quality(_cfg(tmp_path, textures_dir, [_export(tmp_path, NoiseNCA(), "lost", texture="no_such_texture.jpg")]))
    with pytest.raises(FileNotFoundError, match="manifest"):
        run_quality(_cfg(tmp_path, textures_dir, [], manifest=str(tmp_path / "none.json")))
    with pytest.raises(ValueError, match="no models"):
        run_quality(_cfg(tmp_path, textures_dir, []))
    for bad, match in ((dict(runs=0), "runs"), (dict(window=10.0), "window"), (dict(threshold=0.0), "threshold"), (dict(size=8), "size")):
        with pytest.raises(ValueError, match=match):
            run_quality(_cfg(tmp_path, textures_dir, [good], **bad))
    assert not (tmp_path / "quality").exists(), "bad input writes nothing"


def test_cli_bad_input_is_one_line(tmp_path, textures_dir, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["nca-quality", str(tmp_path / "missing"), "--textures-dir", str(textures_dir), "--out", str(tmp_path / "q")])
    with pytest.raises(SystemExit) as e:
        quality_cli.main()
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and err.startswith("error:") and "missing" in err and "\n" not in err


def test_strict_is_a_gate_naming_the_failing_models(tmp_path, textures_dir, monkeypatch, capsys):
    still = _export(tmp_path, NoiseNCA(), "still", image_size=32)  # never grows a texture: fails
    argv = ["nca-quality", still, "--textures-dir", str(textures_dir), "--out", str(tmp_path / "q"), "--horizon", "4", "--window", "2", "--loss-every", "1", "--runs", "1", "--size", "32", "--no-progress"]
    monkeypatch.setattr(sys, "argv", argv)
    quality_cli.main()  # without --strict a failing model is a finding, not an error: exit 0
    assert "1 fail: still" in capsys.readouterr().out
    monkeypatch.setattr(sys, "argv", [*argv, "--strict"])
    with pytest.raises(SystemExit) as e:
        quality_cli.main()
    err = capsys.readouterr().err.strip()
    assert e.value.code == 1 and err == "nca-quality: 1 of 1 models fail the quality gate (--strict): still"
