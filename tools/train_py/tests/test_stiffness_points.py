import csv

import pytest

from nca_lab.eval_results import write_results
from nca_lab.model_format import export_model_folder
from nca_lab.stiffness import StiffnessConfig, run_stiffness
from nca_lab.stiffness_points import confusion, largest_amplification, point_rows, summary
from conftest import active_model

# Euler's |1 + dt lam|: 1 at dt 1 and 0 at dt 0.5 for lam = -2; |0.5 + 1.5i| = 1.581 for the
# oscillation at dt 1, and |0.95 + 0.15i| = 0.962 at dt 0.1. The growing mode (Re > 0) is ignored.
ROW = {"model": "m", "train_solver": "rk4", "eigenvalues_lm": "-2+0j 0.3+0j", "eigenvalues_li": "-0.5+1.5j"}


def run(model, solver, dt, diverged, score=1.0):
    return {"model": model, "texture": "t", "train_solver": "rk4", "train_dt": 1.0, "test_solver": solver, "dt": dt,
            "run": 0, "seed": 7, "steps": 10, "diverged": diverged, "diverged_time": 5.0 if diverged else None,
            "score": None if diverged else score, "max_abs": 1.0}


def test_largest_amplification_over_the_decaying_modes():
    assert largest_amplification(ROW, "euler", 1.0) == pytest.approx(1.5811, abs=1e-4)
    assert largest_amplification(ROW, "euler", 0.1) == pytest.approx(abs(0.95 + 0.15j), abs=1e-4)
    assert largest_amplification(dict(ROW, eigenvalues_li="-2+0j"), "euler", 0.5) == pytest.approx(0.0, abs=1e-12)
    assert largest_amplification(dict(ROW, eigenvalues_lm="0.3+0j", eigenvalues_li="0.1+1j"), "euler", 1.0) == 0.0


def test_points_join_runs_to_their_models_modes():
    rows = [run("m", "euler", 1.0, True), run("m", "euler", 1.0, False, 2.0), run("m", "euler", 0.1, False, 1.0),
            run("m", "rk4", 1.0, False, 0.5), run("m", "dopri5", None, False), run("other", "euler", 1.0, True)]
    points = point_rows([ROW], rows)
    assert [(p["test_solver"], p["dt"]) for p in points] == [("euler", 1.0), ("euler", 0.1), ("rk4", 1.0)]
    first = points[0]
    assert first["runs"] == 2 and first["diverged_runs"] == 1 and first["loss"] == 2.0 and first["train_solver"] == "rk4"
    s = summary(points)
    assert (s["points"], s["damped"], s["damped_diverged"], s["amplified"], s["amplified_diverged"]) == (3, 2, 0, 1, 1)
    assert s["diverged_R_range"] == pytest.approx((1.5811, 1.5811), abs=1e-4)


def test_run_stiffness_against_an_evaluation(tmp_path):
    training = {"source": "test", "texture": "bubbly_0101.jpg", "solver": "heun", "dt": 1.0, "iterations": 1, "final_loss": 1.0}
    folder = export_model_folder(active_model(seed=1, scale=0.3), tmp_path / "m", training).parent
    write_results([run("m", "euler", 1.0, True), run("m", "heun", 0.5, False, 0.7)], tmp_path / "eval")
    cfg = StiffnessConfig(models=[str(folder)], out=str(tmp_path / "out"), horizon=3, size=6, eigenvalues=4, against=str(tmp_path / "eval"))
    run_stiffness(cfg)
    with open(tmp_path / "out" / "stiffness_points.csv") as f:
        saved = list(csv.DictReader(f))
    assert [(p["test_solver"], p["diverged_runs"], p["loss"]) for p in saved] == [("euler", "1", ""), ("heun", "0", "0.7")]
    assert float(saved[0]["largest_R"]) > 0
    text = (tmp_path / "out" / "stiffness_points.md").read_text()
    assert "2 points." in text and "| m | heun | euler | 1 |" in text


def test_an_evaluation_of_other_models_is_refused(tmp_path):
    training = {"source": "test", "texture": "bubbly_0101.jpg", "solver": "heun", "dt": 1.0, "iterations": 1, "final_loss": 1.0}
    folder = export_model_folder(active_model(seed=1, scale=0.3), tmp_path / "m", training).parent
    write_results([run("other", "euler", 1.0, True)], tmp_path / "eval")
    cfg = StiffnessConfig(models=[str(folder)], out=str(tmp_path / "out"), horizon=3, size=6, eigenvalues=4, against=str(tmp_path / "eval"))
    with pytest.raises(ValueError, match="holds none of these models"):
        run_stiffness(cfg)
    assert not (tmp_path / "out").exists(), "refused before any work"


def test_confusion_counts_amplified_and_diverged_points_per_test_point_and_for_the_cruder_solvers():
    def p(train, test, dt, r, diverged):
        return {"train_solver": train, "test_solver": test, "dt": dt, "largest_R": r, "diverged_runs": diverged}

    points = [p("rk4", "euler", 1.0, 1.5, 4), p("heun", "euler", 1.0, 1.2, 0), p("euler", "euler", 1.0, 1.3, 0),
              p("rk4", "heun", 0.5, 0.9, 1), p("rk4", "euler", 0.1, 0.8, 0), p("euler", "rk4", 1.0, 0.5, 0)]  # fmt: skip
    rows = {(r["test"], r["dt"]): r for r in confusion(points)}
    assert rows[("euler", 1.0)] == {"test": "euler", "dt": 1.0, "amplified, diverged": 1, "amplified, lived": 2, "not amplified, diverged": 0, "not amplified, lived": 0}
    cruder = rows[("cruder than the training solver", "1 and 0.5")]  # not the Euler-trained one, not dt 0.1, not a finer test solver
    assert (cruder["amplified, diverged"], cruder["amplified, lived"], cruder["not amplified, diverged"], cruder["not amplified, lived"]) == (1, 1, 1, 0)
    assert sum(v for k, v in rows[("all", "all")].items() if k not in ("test", "dt")) == len(points)
