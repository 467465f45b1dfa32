import copy
import csv
import sys
from dataclasses import replace

import numpy as np
import pytest
import torch

from nca_lab.cli import stiffness as stiffness_cli
from nca_lab.model_format import export_model_folder
from nca_lab.tableaux import get_tableau
from nca_lab.stability import stability_polynomial, stable_dt
from nca_lab.stiffness import StiffnessConfig, jacobian_eigenvalues, jacobian_operator, plot_spectra, run_stiffness
from conftest import active_model


def test_stability_polynomials_are_the_truncated_exponential():
    # Every explicit s-stage method of order s (s <= 4) has R(z) = sum_k z^k / k!, k <= s.
    assert stability_polynomial(get_tableau("euler")) == pytest.approx([1, 1])
    assert stability_polynomial(get_tableau("heun")) == pytest.approx([1, 1, 1 / 2])
    assert stability_polynomial(get_tableau("rk4")) == pytest.approx([1, 1, 1 / 2, 1 / 6, 1 / 24])


def test_stable_dt_on_known_modes():
    euler, rk4 = get_tableau("euler"), get_tableau("rk4")
    # Real decay lam = -2: Euler is stable up to dt = 2 / |lam| = 1, RK4 up to 2.785 / 2.
    assert stable_dt(euler, np.array([-2.0 + 0j])) == pytest.approx(1.0, abs=1e-3)
    assert stable_dt(rk4, np.array([-2.0 + 0j])) == pytest.approx(2.7853 / 2, abs=2e-3)
    # A weakly damped oscillation a + ib grows under Euler once dt > 2|a| / |lam|^2.
    lam = np.array([-0.5 + 1.5j, -0.5 - 1.5j])
    assert stable_dt(euler, lam) == pytest.approx(2 * 0.5 / (0.25 + 2.25), abs=1e-3)
    # The binding mode wins; modes the flow amplifies (Re >= 0) are left out.
    assert stable_dt(euler, np.append(lam, [-10.0 + 0j, 0.3 + 2j])) == pytest.approx(0.2, abs=1e-3)
    assert stable_dt(euler, np.array([0.1 + 1j])) == float("inf")


def test_eigenvalues_match_the_dense_jacobian():
    model = active_model(seed=3, scale=0.5)
    state = model.seed(7, 1, 4, 4)
    m64 = copy.deepcopy(model).double()
    dense = torch.autograd.functional.jacobian(lambda s: m64.field_reference(s.view(state.shape)).reshape(-1), state.double().reshape(-1))
    full = np.linalg.eigvals(dense.numpy())
    op = jacobian_operator(model, state)
    for which, key in (("LM", np.abs), ("LI", lambda z: np.abs(z.imag))):
        found = jacobian_eigenvalues(op, 6, 1e-10, which)
        want = np.sort(key(full))[-6:]
        assert np.sort(key(found)) == pytest.approx(want, rel=1e-6, abs=1e-9)


def test_run_writes_a_row_per_model(tmp_path):
    training = {"source": "test", "texture": "bubbly_0101.jpg", "solver": "heun", "dt": 1.0, "iterations": 1, "final_loss": 1.0}
    folder = export_model_folder(active_model(seed=1, scale=0.3), tmp_path / "m", training).parent
    cfg = StiffnessConfig(models=[str(folder)], out=str(tmp_path / "out"), horizon=3, size=6, eigenvalues=4)
    (row,) = run_stiffness(cfg)
    assert row["train_solver"] == "heun" and row["lam_abs_max"] > 0
    # RK4's region holds Euler's and Heun's along every ray into the left half-plane used here.
    assert row["dt_stable_euler"] <= row["dt_stable_rk4"] and row["dt_stable_heun"] <= row["dt_stable_rk4"]
    with open(tmp_path / "out" / "stiffness.csv") as f:
        (saved,) = list(csv.DictReader(f))
    assert saved["model"] == "m" and float(saved["dt_stable_rk4"]) == pytest.approx(row["dt_stable_rk4"])
    assert "| m | heun |" in (tmp_path / "out" / "stiffness.md").read_text()
    assert (tmp_path / "out" / "stiffness.png").stat().st_size > 1000


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["{missing}"], "missing"),
        (["{model}", "--solvers", "dopri5"], "adaptive"),
        (["{model}", "--eigenvalues", "0"], "--eigenvalues"),
        (["{model}", "--size", "2", "--eigenvalues", "3"], "--size"),
        (["{model}", "--against", "{missing}"], "nca-eval"),
        (["{model}", "--against", "{model}/model.json"], "not an nca-eval results file"),
    ],
)
def test_cli_bad_input_is_one_line(tmp_path, monkeypatch, capsys, argv, needle):
    training = {"source": "test", "texture": "bubbly_0101.jpg", "solver": "euler", "dt": 1.0, "iterations": 1, "final_loss": 1.0}
    model = export_model_folder(active_model(), tmp_path / "m", training).parent
    args = [a.format(missing=tmp_path / "missing", model=model) for a in argv]
    monkeypatch.setattr(sys, "argv", ["nca-stiffness", *args, "--out", str(tmp_path / "out"), "--horizon", "1"])
    with pytest.raises(SystemExit) as e:
        stiffness_cli.main()
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and err.startswith("error:") and needle in err and "\n" not in err
    assert not (tmp_path / "out").exists()


def test_spectra_plot_from_the_csv_rows(tmp_path):
    # stiffness.csv's text columns are enough to redraw the figure (conjugates restored).
    row = {"model": "m", "train_solver": "rk4", "eigenvalues_lm": "-2+0j -0.2+3j", "eigenvalues_li": "-0.2+3j"}
    plot_spectra([row, dict(row, model="n")], tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 1000


def test_a_model_that_overflows_is_refused(tmp_path):
    training = {"source": "test", "texture": "bubbly_0101.jpg", "solver": "euler", "dt": 1.0, "iterations": 1, "final_loss": 1.0}
    model = active_model(seed=2, scale=0.02)
    with torch.no_grad():
        model.w2.weight.mul_(1e4)  # a field this strong grows without bound
    folder = export_model_folder(model, tmp_path / "m", training).parent
    cfg = StiffnessConfig(models=[str(folder)], out=str(tmp_path / "out"), horizon=200, size=6, eigenvalues=4)
    with pytest.raises(ValueError, match="overflowed"):
        run_stiffness(cfg)
    assert not (tmp_path / "out").exists()


def test_the_cache_reuses_a_models_row_until_its_weights_or_settings_change(tmp_path, monkeypatch):
    import nca_lab.stiffness as stiffness

    training = {"source": "test", "texture": "bubbly_0101.jpg", "solver": "euler", "dt": 1.0, "iterations": 1, "final_loss": 1.0}
    model = active_model(seed=2, scale=0.3)
    folder = export_model_folder(model, tmp_path / "m", training).parent
    cfg = StiffnessConfig(models=[str(folder)], out=str(tmp_path / "out"), horizon=3, size=6, eigenvalues=4, cache=str(tmp_path / "cache"))
    (first,) = run_stiffness(cfg)
    measured = []
    real_measure = stiffness._measure
    monkeypatch.setattr(stiffness, "_measure", lambda *a: measured.append(a[0]) or real_measure(*a))
    assert run_stiffness(cfg) == [first] and measured == [], "same weights and settings: the saved row"
    run_stiffness(replace(cfg, horizon=4))
    assert len(measured) == 1, "another horizon is measured again"
    with torch.no_grad():
        model.w2.weight.mul_(0.5)
    export_model_folder(model, tmp_path / "m", training)  # new weights under the same name
    (second,) = run_stiffness(cfg)
    assert len(measured) == 2 and second["lam_abs_max"] != first["lam_abs_max"]
    (tmp_path / "cache" / "m.json").write_text("{not json")
    with pytest.warns(UserWarning, match="unreadable"):
        run_stiffness(cfg)
    assert len(measured) == 3 and "row" in (tmp_path / "cache" / "m.json").read_text()
