import csv
import sys

import pytest

from nca_lab.cli import training_summary as summary_cli
from nca_lab.model import NoiseNCA
from nca_lab.model_format import export_model_folder
from nca_lab.training_summary import write_training_summary


def _export(tmp_path, name, solver, seconds=None, iterations=10):
    training = {"source": "test", "texture": "bubbly_0101.jpg", "solver": solver, "dt": 1.0, "iterations": iterations, "final_loss": 0.5, "image_size": 64}
    if seconds is not None:
        training["seconds"] = seconds
    return export_model_folder(NoiseNCA(), tmp_path / name, training).parent


def test_rows_and_totals_per_solver(tmp_path):
    folders = [_export(tmp_path, "a", "euler", 100.0), _export(tmp_path, "b", "rk4", 360.0, 20), _export(tmp_path, "c", "rk4")]
    rows = write_training_summary(folders, tmp_path / "out")
    assert [r["texture"] for r in rows] == ["bubbly_0101"] * 3
    assert rows[1]["seconds_per_iteration"] == pytest.approx(18.0)
    assert rows[2]["seconds"] is None and rows[2]["seconds_per_iteration"] is None
    with open(tmp_path / "out" / "training.csv") as f:
        table = list(csv.DictReader(f))
    assert [r["model"] for r in table] == ["a", "b", "c"] and table[2]["seconds"] == ""
    md = (tmp_path / "out" / "training.md").read_text()
    # rk4: 2 models, 1 timed, 20 iterations, 360 s = 0.10 h; all: 3 models, 2 timed, 30 iterations, 460 s = 0.13 h
    assert "| rk4 | 2 | 1 | 20 | 0.10 |" in md and "| all | 3 | 2 | 30 | 0.13 |" in md


def test_a_bad_folder_writes_nothing(tmp_path, monkeypatch, capsys):
    good = _export(tmp_path, "a", "euler", 100.0)
    out = tmp_path / "out"
    monkeypatch.setattr(sys, "argv", ["nca-training-summary", str(good), str(tmp_path / "missing"), "--out", str(out)])
    with pytest.raises(SystemExit) as e:
        summary_cli.main()
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and err.startswith("error:") and "missing" in err and "\n" not in err
    assert not out.exists()
