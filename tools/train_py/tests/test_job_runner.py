"""The study's job grid through one job runner (job_runner.py, jobs.py): jobs are idempotent and
keyed by their inputs; nca-study --models makes the tables from any set of models. (That local
worker processes and a Dask LocalCluster give identical results, killed workers or not:
test_worker_faults.py.)"""

import json
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from conftest import active_model
from nca_lab.eval_config import EvalConfig
from nca_lab.evaluate import evaluate
from nca_lab.job_runner import run_jobs
from nca_lab.jobs import TrainJob
from nca_lab.study import PRESETS


def test_training_job_reuses_finished_models_and_refuses_other_inputs(textures_dir, tmp_path):
    cfg = replace(PRESETS["smoke"].train, image=str(textures_dir / "bubbly_0101.jpg"), out_dir=str(tmp_path / "m"), progress=False)
    [export] = TrainJob([cfg]).run()
    stamp = (tmp_path / "m/export/model.json").stat().st_mtime_ns
    assert TrainJob([cfg]).run() == [export]
    assert (tmp_path / "m/export/model.json").stat().st_mtime_ns == stamp, "a finished job is reused, not redone"
    with pytest.raises(ValueError, match="other settings"):
        TrainJob([replace(cfg, solver="rk4")]).run()


def test_unknown_workers_count_is_refused():
    with pytest.raises(ValueError, match="workers"):
        run_jobs([object()], None, workers=0)  # type: ignore[list-item]


def _eval_cfg(textures_dir, tmp_path, models, **kw):
    base = EvalConfig(models=models, textures_dir=str(textures_dir), out=str(tmp_path / "eval"), solvers=("euler",), dts=(1.0,), horizon=2.0, window=1.0, loss_every=1.0, runs=1, size=32, progress=False)
    return replace(base, **kw)


def test_evaluation_cache_is_keyed_by_weights_and_survives_a_corrupt_partial(textures_dir, tmp_path):
    from nca_lab.model_format import export_model_folder

    meta = {"source": "test", "texture": "bubbly_0101.jpg", "solver": "euler", "dt": 1.0}
    path = str(export_model_folder(active_model(seed=1), tmp_path / "a" / "model", meta).parent)
    first = evaluate(_eval_cfg(textures_dir, tmp_path, [path]))
    # Another model in a folder of the same name must not get the first one's scores.
    other = str(export_model_folder(active_model(seed=2), tmp_path / "b" / "model", meta).parent)
    second = evaluate(_eval_cfg(textures_dir, tmp_path, [other]))
    assert first[0]["score"] != second[0]["score"]
    partial = tmp_path / "eval/partial/model.json"
    partial.write_text(partial.read_text()[:20])  # a write cut short
    with pytest.warns(UserWarning, match="unreadable"):
        again = evaluate(_eval_cfg(textures_dir, tmp_path, [other]))
    assert again == second
    assert json.loads(partial.read_text())["rows"] == second


def test_evaluation_cache_follows_moved_textures_by_their_content(textures_dir, tmp_path):
    from nca_lab.model_format import export_model_folder

    meta = {"source": "test", "texture": "bubbly_0101.jpg", "solver": "euler", "dt": 1.0}
    path = str(export_model_folder(active_model(seed=1), tmp_path / "a" / "model", meta).parent)
    first = evaluate(_eval_cfg(textures_dir, tmp_path, [path]))
    partial = tmp_path / "eval/partial/model.json"
    saved = json.loads(partial.read_text())
    assert "textures_dir" not in saved["settings"], "where the targets are is not what they are"
    # A cache from before carries textures_dir, and holds all the same.
    saved["settings"]["textures_dir"] = "../elsewhere/textures"
    partial.write_text(json.dumps(saved))
    stamp = partial.stat().st_mtime_ns
    moved = tmp_path / "moved"
    moved.mkdir()
    shutil.copy(textures_dir / "bubbly_0101.jpg", moved)
    assert evaluate(_eval_cfg(moved, tmp_path, [path])) == first
    assert partial.stat().st_mtime_ns == stamp, "read back, not evaluated again"
    # Another image under the same name is another target: evaluated again.
    shutil.copy(textures_dir / "dotted_0201.jpg", moved / "bubbly_0101.jpg")
    assert evaluate(_eval_cfg(moved, tmp_path, [path]))[0]["score"] != first[0]["score"]


def test_study_models_groups_imports_by_their_file_names(textures_dir, tmp_path):
    paths = []
    for k, solver in enumerate(["euler", "rk4", "euler", "rk4"]):
        p = tmp_path / f"{solver}_{k}.pt"
        torch.save(active_model(seed=k).state_dict(), p)
        paths.append(str(p))
    out = tmp_path / "study"
    cmd = [str(Path(sys.executable).parent / "nca-study"), "--preset", "smoke", "--models", *paths, "--solver-pattern", "{solver}_{index}",
           "--noise-level", "1.0", "--texture", str(textures_dir / "bubbly_0101.jpg"), "--out", str(out), "--no-progress"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    rows = json.loads((out / "eval/results.json").read_text())
    assert {(r["model"], r["train_solver"]) for r in rows} == {("euler_0", "euler"), ("rk4_1", "rk4"), ("euler_2", "euler"), ("rk4_3", "rk4")}
    assert "Table II" in (out / "tables.md").read_text()
