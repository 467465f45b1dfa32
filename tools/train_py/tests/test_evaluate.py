import json
import math

import pytest
import torch

from nca_lab.eval_config import EvalConfig
from nca_lab.eval_results import read_results
from nca_lab.eval_runners import run_point
from nca_lab.evaluate import evaluate
from nca_lab.loss import TextureLoss
from nca_lab.model_format import export_model_folder
from nca_lab.tableaux import TABLEAUX
from conftest import active_model


def _export(tmp_path, model, name, texture="bubbly_0101.jpg", solver="euler"):
    return str(export_model_folder(model, tmp_path / name, {"source": "test", "texture": texture, "solver": solver, "dt": 1.0}).parent)


def _cfg(tmp_path, textures_dir, models, **kw):
    base = dict(models=models, textures_dir=str(textures_dir), out=str(tmp_path / "eval"), solvers=("euler", "rk4"), dts=(1.0, 0.5), horizon=4.0, window=2.0, loss_every=1.0, runs=2, size=32, progress=False)
    base.update(kw)
    return EvalConfig(**base)


def test_grid_rows_and_outputs(tmp_path, textures_dir):
    path = _export(tmp_path, active_model(), "calm")
    rows = evaluate(_cfg(tmp_path, textures_dir, [path]))
    assert len(rows) == 2 * 2 * 2
    assert {(r["test_solver"], r["dt"]) for r in rows} == {("euler", 1.0), ("euler", 0.5), ("rk4", 1.0), ("rk4", 0.5)}
    assert all(not r["diverged"] and r["score"] > 0 and r["max_abs"] < 10 for r in rows)
    assert {r["steps"] for r in rows if r["dt"] == 0.5} == {8}
    assert (tmp_path / "eval/results.csv").read_text().startswith("model,texture,train_solver")
    assert read_results(tmp_path / "eval") == json.loads((tmp_path / "eval/results.json").read_text())
    assert read_results(tmp_path / "eval/results.csv") == read_results(tmp_path / "eval"), "the CSV reads back the same rows"
    assert (tmp_path / "eval/images/calm__rk4__dt0.5.png").is_file()


def test_divergence_is_reported_not_scored(tmp_path, textures_dir):
    wild = active_model(scale=3.0)  # large W2: the state blows up within a few steps
    rows = evaluate(_cfg(tmp_path, textures_dir, [_export(tmp_path, wild, "wild")], solvers=("euler",), dts=(1.0,)))
    assert all(r["diverged"] and r["score"] is None and r["diverged_time"] <= 4.0 for r in rows)


EULER = TABLEAUX["euler"]


def test_score_is_the_mean_over_the_window(textures_dir):
    from nca_lab.images import load_target

    m = active_model()
    loss = TextureLoss(load_target(textures_dir / "bubbly_0101.jpg", 32))
    cfg = EvalConfig(horizon=3.0, window=2.0, loss_every=1.0, runs=1, size=32, seed=5)
    res = run_point(m, loss, "euler", 1.0, cfg)
    gen = torch.Generator().manual_seed(5)
    with torch.no_grad():
        x = m.seed(5, 1, 32, 32)
        s2 = m.step(m.step(x, EULER, 1.0), EULER, 1.0)  # window starts after step 1: samples at t = 2, 3
        l2 = loss(s2[:, :3] + 0.5, gen)
        l3 = loss(m.step(s2, EULER, 1.0)[:, :3] + 0.5, gen)
    assert math.isclose(res.scores[0], ((l2 + l3) / 2).item(), rel_tol=1e-4)


def test_the_target_is_at_the_models_training_size_not_the_grids(tmp_path, textures_dir):
    """A 64 px model on a 32 px grid is scored against the 64 px target (eval_models.target_size): the
    pixel scale it learned. The same weights recorded as trained at 32 px score differently."""
    from nca_lab.images import load_target

    m = active_model()
    paths = [
        str(export_model_folder(m, tmp_path / f"m{size}", {"source": "test", "texture": "bubbly_0101.jpg", "solver": "euler", "dt": 1.0, "image_size": size}).parent)
        for size in (32, 64)
    ]
    cfg = _cfg(tmp_path, textures_dir, paths, solvers=("euler",), dts=(1.0,), runs=1)
    scores = {r["model"]: r["score"] for r in evaluate(cfg)}
    for size in (32, 64):
        want = run_point(m, TextureLoss(load_target(textures_dir / "bubbly_0101.jpg", size)), "euler", 1.0, cfg).scores[0]
        assert math.isclose(scores[f"m{size}"], want, rel_tol=1e-4), size
    assert not math.isclose(scores["m32"], scores["m64"], rel_tol=1e-2)


def test_evaluation_resumes_from_partial_results(tmp_path, textures_dir):
    path = _export(tmp_path, active_model(), "m")
    cfg = _cfg(tmp_path, textures_dir, [path], solvers=("euler",), dts=(1.0,))
    first = evaluate(cfg)
    partial = tmp_path / "eval/partial/m.json"
    doc = json.loads(partial.read_text())
    doc["rows"][0]["score"] = 123.0  # a marker: a rerun must read it back rather than recompute
    partial.write_text(json.dumps(doc))
    again = evaluate(cfg)
    assert again[0]["score"] == 123.0 and len(again) == len(first)
    changed = evaluate(_cfg(tmp_path, textures_dir, [path], solvers=("euler",), dts=(1.0,), runs=3))
    assert len(changed) == 3 and changed[0]["score"] != 123.0, "different settings recompute"


def test_bad_evaluation_input(tmp_path, textures_dir):
    with pytest.raises(ValueError, match="unknown solver"):
        evaluate(_cfg(tmp_path, textures_dir, ["x"], solvers=("euler", "rk5")))
    with pytest.raises(ValueError, match="window"):
        evaluate(_cfg(tmp_path, textures_dir, ["x"], window=10.0))
    with pytest.raises(ValueError, match="does not exist"):
        evaluate(_cfg(tmp_path, textures_dir, [str(tmp_path / "missing.pt")]))
