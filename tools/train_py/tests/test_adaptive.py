"""The adaptive test solvers: embedded pairs run by the tableau executor,
the error norm and the step-size controller; their evaluation (nca-eval, nca-study), its cache
key, batching, rows and the exact-flow tables; the golden fixture for the TypeScript engines."""

from __future__ import annotations

import base64
import json
import math
import sys
from dataclasses import replace
from fractions import Fraction as F
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import torch

from nca_lab.cli import evaluate as eval_cli
from nca_lab.cli import study as study_cli
from nca_lab.eval_config import EvalConfig, sample_times
from nca_lab.eval_results import read_results, write_results
from nca_lab.eval_runners import run_point
from nca_lab.evaluate import evaluate
from nca_lab.loss import TextureLoss
from nca_lab.model import NoiseNCA
from nca_lab.model_format import export_model_folder
from nca_lab.solvers import AdaptiveIntegrator, Controller, StepSizeTooSmall, embedded_step, error_norm, rk_step, solve_adaptive
from nca_lab.study import write_tables
from nca_lab.study_tables import aggregate, aggregate_exact, axes, convergence_table, exact_flow_table, loss_table, per_texture_table
from nca_lab.tableaux import EMBEDDED_PAIRS, TABLEAUX, get_tableau

from conftest import REPO, active_model, cli_error

PAIRS = list(EMBEDDED_PAIRS)
# A damped rotation: y' = A y, eigenvalues -0.5 +- 2i, exact solution expm(A t) y0.
A = np.array([[-0.5, 2.0], [-2.0, -0.5]])
# A slowly damped one (eigenvalues -0.1 +- i) for the tolerance test, so |y| stays of order 1.
A_SLOW = np.array([[-0.1, 1.0], [-1.0, -0.1]])
Y0 = np.array([1.0, 0.5])


def _linear(y):
    return y @ torch.as_tensor(A.T, dtype=y.dtype)


def _f(_t, y):
    return _linear(y)


def _y0(groups: int = 1) -> torch.Tensor:
    return torch.from_numpy(np.stack([Y0] * groups))


# --- The pairs as data ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", PAIRS)
def test_pair_is_consistent_data(name):
    p = EMBEDDED_PAIRS[name]
    assert p.fsal, "both pairs are FSAL: the last row of a is b"
    assert math.isclose(sum(p.b), 1.0) and math.isclose(sum(p.b_hat), 1.0)
    assert list(p.a[-1]) == list(p.b) and p.b[-1] == 0.0 and p.c[-1] == 1.0
    for i in range(p.stages):
        assert all(v == 0.0 for v in p.a[i][i:]), "explicit: strictly lower triangular"
        assert math.isclose(sum(p.a[i]), p.c[i], abs_tol=1e-15)
    assert all(math.isclose(e, b - bh, abs_tol=1e-16) for e, b, bh in zip(p.e, p.b, p.b_hat))
    assert (p.order, p.embedded_order, p.stages) == {"bs3": (3, 2, 4), "dopri5": (5, 4, 7)}[name]


def test_dopri5_weights_are_dormand_and_prince():
    p = EMBEDDED_PAIRS["dopri5"]
    assert p.b_hat[-1] == float(F(1, 40)) and p.b[2] == float(F(500, 1113)) and p.a[4][3] == float(F(-212, 729))


def test_the_fixed_step_tableaux_are_unchanged():
    # tests/fixtures/tableaux.json (checked by the TypeScript side against src/solvers/tableaux.ts) holds only these.
    assert list(TABLEAUX) == ["euler", "heun", "midpoint", "ralston", "ssprk3", "rk4"]
    fixture = json.loads((REPO / "tests/fixtures/tableaux.json").read_text())["tableaux"]
    assert fixture == {name: t.to_json() for name, t in TABLEAUX.items()}
    with pytest.raises(ValueError, match="'dopri5' is adaptive.*choose a fixed-step one"):
        get_tableau("dopri5")  # so nca-train refuses it


# --- Order, tolerance, FSAL, rejection, dt_min -----------------------------------------------------


def _slope(tableau) -> float:
    exact = scipy.linalg.expm(A * 1.0) @ Y0
    steps, errors = [16, 32, 64, 128], []
    for n in steps:
        y, dt = Y0.copy(), 1.0 / n
        for k in range(n):
            y = rk_step(lambda _t, v: A @ v, y, k * dt, dt, tableau)
        errors.append(np.abs(y - exact).max())
    return -np.polyfit(np.log(steps), np.log(errors), 1)[0]


@pytest.mark.parametrize("name", PAIRS)
def test_both_solutions_of_a_pair_show_their_order_on_a_linear_ode(name):
    p = EMBEDDED_PAIRS[name]
    high, low = _slope(p.tableau), _slope(p.embedded)
    print(f"{name}: slopes {high:.3f} (order {p.order}), embedded {low:.3f} (order {p.embedded_order})")
    assert abs(high - p.order) < 0.3, f"{name}: {high:.3f}"
    assert abs(low - p.embedded_order) < 0.3, f"{name} embedded: {low:.3f}"


@pytest.mark.parametrize("name", PAIRS)
def test_the_error_estimate_is_the_difference_of_the_two_solutions(name):
    p = EMBEDDED_PAIRS[name]
    y = _y0()
    y_new, error, k_last = embedded_step(lambda _t, v: _linear(v), y, 0.0, 0.1, p)
    low = rk_step(lambda _t, v: _linear(v), y, 0.0, 0.1, p.embedded)
    assert torch.allclose(y_new, rk_step(lambda _t, v: _linear(v), y, 0.0, 0.1, p.tableau), atol=1e-15, rtol=0)
    assert torch.allclose(error, y_new - low, atol=1e-15, rtol=0)
    assert torch.equal(k_last, _linear(y_new)), "FSAL: the last stage is f(y_new)"


@pytest.mark.parametrize("name", PAIRS)
def test_the_tolerance_is_respected_on_a_known_solution(name):
    # Global error after one turn (t = 2 pi) in the controller's own norm, for several rtol:
    # within a small multiple of the tolerance, and shrinking with it.
    t_end = 2 * math.pi
    exact = torch.from_numpy(scipy.linalg.expm(A_SLOW * t_end) @ Y0)[None]
    slow = torch.from_numpy(A_SLOW.T.copy())
    norms = []
    for rtol in (1e-3, 1e-5, 1e-7, 1e-9):
        ctrl = Controller(rtol=rtol, atol=rtol * 1e-2, dt_min=1e-9)
        integ = solve_adaptive(lambda _t, y: y @ slow, _y0(), t_end, EMBEDDED_PAIRS[name], ctrl)
        assert float(integ.t[0]) == t_end
        sc = ctrl.atol + ctrl.rtol * exact.abs()
        norm = float(((integ.y - exact) / sc).square().mean().sqrt())
        norms.append(norm)
        print(f"{name} rtol {rtol:g}: {int(integ.accepted[0])} steps, {int(integ.rejected[0])} rejected, global error {norm:.2f} x tolerance")
        assert norm < 10.0, f"{name} at rtol {rtol:g}: global error {norm:.2f} x the tolerance"
    abs_errors = [n * r for n, r in zip(norms, (1e-3, 1e-5, 1e-7, 1e-9))]
    assert all(b < a for a, b in zip(abs_errors, abs_errors[1:]))


def _counting(field):
    calls = [0]

    def f(t, y):
        calls[0] += 1
        return field(y)

    return f, calls


@pytest.mark.parametrize("name", PAIRS)
def test_fsal_saves_one_field_evaluation_per_accepted_step(name):
    pair = EMBEDDED_PAIRS[name]
    ctrl = Controller(rtol=1e-6, atol=1e-8, dt_min=1e-9)
    f, calls = _counting(_linear)
    with_fsal = solve_adaptive(f, _y0(), 3.0, pair, ctrl)
    g, calls_plain = _counting(_linear)
    without = solve_adaptive(g, _y0(), 3.0, replace(pair, fsal=False), ctrl)
    accepted, rejected = int(with_fsal.accepted[0]), int(with_fsal.rejected[0])
    assert with_fsal.history == without.history and torch.equal(with_fsal.y, without.y), "the same steps"
    # f(y0), initial_dt's one extra, then stages - 1 per attempt; without FSAL f(y_new) after each accepted step.
    assert calls[0] == with_fsal.evaluations == 2 + (pair.stages - 1) * (accepted + rejected)
    assert calls_plain[0] == calls[0] + accepted
    print(f"{name}: {accepted} accepted, {rejected} rejected, {calls[0]} evaluations with FSAL, {calls_plain[0]} without")


def test_a_rejected_step_is_retried_smaller_from_the_same_state():
    pair, ctrl = EMBEDDED_PAIRS["dopri5"], Controller(rtol=1e-6, atol=1e-9)
    integ = AdaptiveIntegrator(lambda _g: _f, _y0(), pair, ctrl, first_dt=3.0)
    y0 = integ.y.clone()
    first = integ.attempt()
    assert not bool(first.accepted[0]) and float(first.error[0]) > 1
    assert torch.equal(integ.y, y0) and float(integ.t[0]) == 0.0, "a rejected step leaves the state and time"
    assert ctrl.fac_min * 3.0 <= float(integ.dt[0]) < 0.9 * 3.0
    while not bool((a := integ.attempt()).accepted[0]):
        pass
    assert int(integ.rejected[0]) >= 1 and int(integ.accepted[0]) == 1
    assert float(integ.t[0]) == float(a.dt[0]) and float(a.error[0]) <= 1
    assert float(integ.dt[0]) <= float(a.dt[0]), "no growth right after a rejection"
    integ.advance_to(2.0)
    exact = scipy.linalg.expm(A * 2.0) @ Y0
    assert np.abs(integ.y[0].numpy() - exact).max() < 1e-4


def test_a_step_size_below_dt_min_is_an_error():
    # y' = y^2, y(0) = 1 blows up at t = 1: the controller cannot pass it.
    ctrl = Controller(rtol=1e-3, atol=1e-6, dt_min=1e-3)
    with pytest.raises(StepSizeTooSmall, match=r"dopri5: the step size would fall below dt_min = 0.001 at t = 0\.9"):
        solve_adaptive(lambda _t, y: y * y, torch.ones(1, 1, dtype=torch.float64), 2.0, EMBEDDED_PAIRS["dopri5"], ctrl)


def test_a_nan_state_stops_with_an_error_instead_of_retrying_for_ever():
    # initial_dt of a NaN state is NaN, and NaN < dt_min is false: the old check retried for ever.
    with pytest.raises(StepSizeTooSmall, match="dopri5: the step size would fall below dt_min"):
        solve_adaptive(lambda _t, y: y, torch.full((1, 3), math.nan, dtype=torch.float64), 1.0, EMBEDDED_PAIRS["dopri5"], Controller())


def test_dt_max_bounds_every_step_and_stop_times_are_hit_exactly():
    ctrl = Controller(dt_max=0.7)
    integ = AdaptiveIntegrator(lambda _g: (lambda _t, y: torch.zeros_like(y)), torch.ones(2, 3), EMBEDDED_PAIRS["bs3"], ctrl)
    for stop in (1.0, 2.5, 10.0):
        integ.advance_to(stop)
        assert integ.t.tolist() == [stop, stop]
    steps = [h for h, _ in integ.history[0]]
    assert max(steps) <= 0.7 * 1.01 and integ.dt_stats(0)["dt_max"] <= 0.7
    assert int(integ.rejected[0]) == 0 and integ.dt_stats(0)["dt_median"] == pytest.approx(0.7, rel=1e-6)


def test_groups_are_independent():
    # Two groups with different dynamics in one batch each follow their own solve.
    scale = torch.tensor([[1.0], [8.0]], dtype=torch.float64)
    y0 = _y0(2)

    def field_for(groups):
        s = scale[groups]
        return lambda _t, y: _linear(y) * s

    ctrl = Controller(rtol=1e-5, atol=1e-8, dt_min=1e-9)
    both = AdaptiveIntegrator(field_for, y0, EMBEDDED_PAIRS["dopri5"], ctrl)
    both.advance_to(1.0)
    for g in (0, 1):
        alone = AdaptiveIntegrator(lambda _groups, g=g: field_for([g]), y0[g : g + 1], EMBEDDED_PAIRS["dopri5"], ctrl)
        alone.advance_to(1.0)
        assert alone.history[0] == both.history[g] and torch.equal(alone.y[0], both.y[g])
    assert both.accepted[1] > both.accepted[0]


def test_error_norm_is_the_rms_over_every_cell_and_channel_per_group():
    y0 = torch.ones(2, 3, 4, 4)
    y1 = 2 * torch.ones(2, 3, 4, 4)
    err = torch.zeros(2, 3, 4, 4)
    err[0, 1, 2, 3] = 8.0  # one value of group 0: sqrt(mean) = sqrt((8 / (1 + 1 * 2))^2 / 48)
    err[1] = float("nan")
    norm = error_norm(err, y0, y1, rtol=1.0, atol=1.0)
    assert norm[0].item() == pytest.approx(8 / 3 / math.sqrt(48)) and norm[1].item() == math.inf


def test_adaptive_rollouts_of_a_model_converge_as_the_tolerance_tightens():
    # Both pairs approach one state (the exact flow) on an NCA; the ReLU field is only piecewise
    # smooth, so the errors shrink less regularly than on the linear ODE.
    m = active_model(seed=3, scale=0.05).double()
    x = m.seed(4, 1, 16, 16).double()
    field = lambda _t, y: m.field_reference(y)  # noqa: E731
    with torch.no_grad():
        ref = solve_adaptive(field, x, 4.0, EMBEDDED_PAIRS["dopri5"], Controller(rtol=1e-7, atol=1e-9, dt_min=1e-9)).y
        euler = rk_step(field, x, 0.0, 4.0, TABLEAUX["euler"])
        for name in PAIRS:
            errors = []
            for rtol in (1e-3, 1e-5):
                y = solve_adaptive(field, x, 4.0, EMBEDDED_PAIRS[name], Controller(rtol=rtol, atol=rtol * 1e-2, dt_min=1e-9)).y
                errors.append(float((y - ref).abs().max()))
            print(f"{name}: max error {errors[0]:.2e} at rtol 1e-3, {errors[1]:.2e} at 1e-5")
            assert errors[1] < errors[0] / 10 and errors[0] < 50 * 1e-3 and errors[1] < 50 * 1e-5
    assert float((euler - ref).abs().max()) > 100 * errors[0]


# --- Evaluation --------------------------------------------------------------------------------


def _export(tmp_path: Path, model: NoiseNCA, name: str, texture: str = "bubbly_0101.jpg", solver: str = "rk4") -> str:
    return str(export_model_folder(model, tmp_path / name, {"source": "test", "texture": texture, "solver": solver, "dt": 1.0}).parent)


def _cfg(tmp_path: Path, textures_dir: Path, models: list[str], **kw) -> EvalConfig:
    base = dict(models=models, textures_dir=str(textures_dir), out=str(tmp_path / "eval"), solvers=("dopri5",), dts=(1.0,),
                horizon=6.0, window=3.0, loss_every=1.0, runs=2, size=32, progress=False, device="cpu")  # fmt: skip
    base.update(kw)
    return EvalConfig(**base)


def test_sample_times_are_the_fixed_step_ones_at_dt_1():
    cfg = EvalConfig(horizon=1000.0, window=300.0, loss_every=10.0)
    assert sample_times(cfg) == [700.0 + 10.0 * j for j in range(1, 31)]
    assert sample_times(replace(cfg, horizon=4.0, window=2.0, loss_every=3.0)) == []


def test_adaptive_rows_and_outputs(tmp_path, textures_dir):
    path = _export(tmp_path, active_model(), "calm")
    rows = evaluate(_cfg(tmp_path, textures_dir, [path], solvers=("euler", "bs3", "dopri5"), dts=(1.0, 0.5)))
    assert [(r["test_solver"], r["dt"]) for r in rows] == [("euler", 1.0)] * 2 + [("euler", 0.5)] * 2 + [("bs3", None)] * 2 + [("dopri5", None)] * 2
    for r in rows[4:]:
        assert not r["diverged"] and r["score"] > 0 and r["rtol"] == 1e-3 and r["atol"] == 1e-6
        assert r["steps"] >= 4 and r["rejected_steps"] >= 0 and 0 < r["dt_min"] <= r["dt_median"] <= r["dt_max"] <= 10.0
    header = (tmp_path / "eval/results.csv").read_text().splitlines()[0]
    assert header.endswith("max_abs,rtol,atol,rejected_steps,dt_median,dt_min,dt_max")
    assert read_results(tmp_path / "eval") == json.loads((tmp_path / "eval/results.json").read_text())
    assert read_results(tmp_path / "eval/results.csv") == read_results(tmp_path / "eval"), "the CSV reads back the same rows"
    assert (tmp_path / "eval/images/calm__dopri5.png").is_file() and (tmp_path / "eval/images/calm__euler__dt0.5.png").is_file()
    # At dt 0.5 Euler is close to the exact flow already; the exact flow's two solvers agree closer still.
    by = {(r["test_solver"], r["dt"], r["run"]): r["score"] for r in rows}
    for run in (0, 1):
        assert by[("bs3", None, run)] == pytest.approx(by[("dopri5", None, run)], rel=1e-3)
    fixed_only = evaluate(_cfg(tmp_path, textures_dir, [path], solvers=("euler",), out=str(tmp_path / "fixed")))
    assert (tmp_path / "fixed/results.csv").read_text().splitlines()[0].endswith(",score,max_abs"), "fixed-step outputs unchanged"
    assert all("rtol" not in r for r in fixed_only)


def test_a_diverging_model_diverges_under_the_exact_flow(tmp_path, textures_dir):
    wild = _export(tmp_path, active_model(scale=3.0), "wild")
    rows = evaluate(_cfg(tmp_path, textures_dir, [wild], solvers=("bs3",), horizon=4.0, window=2.0))
    assert all(r["diverged"] and r["score"] is None and 0 < r["diverged_time"] <= 4.0 for r in rows)


def test_adaptive_results_batched_equal_one_model_at_a_time(textures_dir, tmp_path):
    paths = []
    for k, texture in enumerate(["bubbly_0101.jpg", "dotted_0201.jpg", "bubbly_0101.jpg"]):
        model = active_model(seed=k, scale=(0.02, 3.0, 0.05)[k])  # model 1 diverges, model 2 moves faster than model 0
        paths.append(_export(tmp_path, model, f"m{k}", texture))
    base = _cfg(tmp_path, textures_dir, [], solvers=("bs3", "dopri5"), horizon=5.0, window=3.0)
    together = evaluate(replace(base, models=paths, out=str(tmp_path / "together")))
    alone = [row for p in paths for row in evaluate(replace(base, models=[p], out=str(tmp_path / "alone" / p[-2:])))]
    assert len(together) == len(alone) == 3 * 2 * 2
    assert any(r["diverged"] for r in together) and not all(r["diverged"] for r in together)
    assert len({r["steps"] for r in together if not r["diverged"]}) > 1, "the runs took their own steps"
    for t, a in zip(together, alone):
        assert {k: v for k, v in t.items() if k != "score"} == {k: v for k, v in a.items() if k != "score"}
        assert (t["score"] is None) == (a["score"] is None)
        if t["score"] is not None:  # one VGG pass over more images may round differently
            assert t["score"] == pytest.approx(a["score"], rel=1e-5)
    single = evaluate(replace(base, models=paths, out=str(tmp_path / "single"), batch_cells=1))
    assert single == alone


def test_the_adaptive_score_is_the_mean_over_the_window_at_the_sample_times(textures_dir):
    from nca_lab.images import load_target

    m = active_model()
    loss = TextureLoss(load_target(textures_dir / "bubbly_0101.jpg", 32))
    cfg = EvalConfig(horizon=3.0, window=2.0, loss_every=1.0, runs=1, size=32, seed=5, solvers=("dopri5",))
    res = run_point(m, loss, "dopri5", None, cfg)
    gen = torch.Generator().manual_seed(5)
    integ = AdaptiveIntegrator(lambda _g: (lambda _t, y: m.field(y)), m.seed(5, 1, 32, 32).contiguous(memory_format=torch.channels_last), EMBEDDED_PAIRS["dopri5"], Controller())
    with torch.no_grad():
        integ.advance_to(2.0)
        l2 = loss(integ.y[:, :3] + 0.5, gen)
        integ.advance_to(3.0)
        l3 = loss(integ.y[:, :3] + 0.5, gen)
    assert math.isclose(res.scores[0], ((l2 + l3) / 2).item(), rel_tol=1e-5)
    assert res.steps[0] == integ.dt_stats(0)


def _marked(partial: Path) -> None:
    doc = json.loads(partial.read_text())
    doc["rows"][0]["score"] = 123.0
    partial.write_text(json.dumps(doc))


def test_the_result_cache_keys_on_the_tolerances(tmp_path, textures_dir):
    path = _export(tmp_path, active_model(), "m")
    cfg = _cfg(tmp_path, textures_dir, [path], horizon=2.0, window=1.0)
    partial = tmp_path / "eval/partial/m.json"
    evaluate(cfg)
    _marked(partial)
    assert evaluate(cfg)[0]["score"] == 123.0, "same settings: read back"
    for change in ({"rtol": 1e-4}, {"atol": 1e-7}, {"dt_max": 5.0}, {"dt_min": 1e-5}):
        _marked(partial)
        again = evaluate(replace(cfg, **change))
        assert again[0]["score"] != 123.0, f"{change}: recomputed"
        key = next(iter(change))
        assert json.loads(partial.read_text())["settings"][key] == change[key]
    # A fixed-step evaluation does not depend on the tolerances: its cache ignores them.
    fixed = replace(cfg, solvers=("euler",))
    evaluate(fixed)
    _marked(partial)
    assert evaluate(replace(fixed, rtol=1e-2, atol=1e-3))[0]["score"] == 123.0
    assert "rtol" not in json.loads(partial.read_text())["settings"]


# --- Command lines -----------------------------------------------------------------------------


TINY = ["--horizon", "2", "--window", "1", "--loss-every", "1", "--runs", "1", "--size", "16", "--no-progress", "--device", "cpu"]
BAD_FLAGS = [
    (["--rtol", "nan"], "--rtol must be a positive finite number, got nan"),
    (["--rtol", "0"], "--rtol must be a positive finite number"),
    (["--rtol=-1e-3"], "--rtol must be a positive finite number"),
    (["--rtol", "inf"], "--rtol must be a positive finite number"),
    (["--rtol", "1e-9"], "--rtol must be in [1e-06, 1)"),
    (["--atol", "nan"], "--atol must be a positive finite number, got nan"),
    (["--atol", "0"], "--atol must be a positive finite number"),
    (["--atol=-1"], "--atol must be a positive finite number"),
    (["--atol", "inf"], "--atol must be a positive finite number"),
    (["--dt-min", "nan"], "--dt-min must be a positive finite number, got nan"),
    (["--dt-max", "0"], "--dt-max must be a positive finite number"),
    (["--dt-min", "5", "--dt-max", "1"], "--dt-min must be below --dt-max, got 5.0 and 1.0"),
]


@pytest.mark.parametrize("flags,match", BAD_FLAGS, ids=[" ".join(f) for f, _ in BAD_FLAGS])
def test_bad_tolerances_are_refused_before_work(tmp_path, textures_dir, monkeypatch, capsys, flags, match):
    path = _export(tmp_path, active_model(), "m")
    args = [path, *TINY, "--solvers", "dopri5", "--textures-dir", textures_dir, "--out", tmp_path / "eval", *flags]
    assert match in cli_error(eval_cli.main, args, monkeypatch, capsys)
    assert not (tmp_path / "eval").exists()
    study = ["--models", path, "--test-solvers", "euler", "bs3", "--textures-dir", textures_dir, "--out", tmp_path / "study", "--no-progress", *flags]
    assert match in cli_error(study_cli.main, study, monkeypatch, capsys)
    assert not (tmp_path / "study").exists()
    preset = ["--preset", "smoke", "--test-solvers", "dopri5", "--textures-dir", textures_dir, "--out", tmp_path / "study", *flags]
    assert match in cli_error(study_cli.main, preset, monkeypatch, capsys), "refused before any training"
    assert not (tmp_path / "study").exists()


def test_other_adaptive_flags_are_checked(tmp_path, textures_dir, monkeypatch, capsys):
    path = _export(tmp_path, active_model(), "m")
    base = [path, *TINY, "--textures-dir", textures_dir, "--out", tmp_path / "eval"]
    assert "--dt-min must be below --dt-max" in cli_error(eval_cli.main, [*base, "--solvers", "bs3", "--dt-min", "2", "--dt-max", "1"], monkeypatch, capsys)
    assert "--dt-max must be a positive finite number" in cli_error(eval_cli.main, [*base, "--dt-max", "inf"], monkeypatch, capsys)
    assert "unknown solver 'rk45'; choose one of euler, heun, midpoint, ralston, ssprk3, rk4, bs3, dopri5" in cli_error(
        eval_cli.main, [*base, "--solvers", "rk45"], monkeypatch, capsys
    )
    assert "unknown solver 'rk45'" in cli_error(study_cli.main, ["--models", path, "--test-solvers", "rk45", "--out", tmp_path / "s"], monkeypatch, capsys)
    assert not (tmp_path / "eval").exists() and not (tmp_path / "s").exists()


def test_a_step_size_below_dt_min_stops_the_evaluation_with_one_line(tmp_path, textures_dir, monkeypatch, capsys):
    # dt_min 5: the first steps are far too large for the tolerance, and no retry may go below 5.
    path = _export(tmp_path, active_model(scale=0.5), "fast")
    args = [path, *TINY, "--horizon", "20", "--window", "10", "--solvers", "dopri5", "--dt-min", "5", "--rtol", "1e-6", "--textures-dir", textures_dir, "--out", tmp_path / "eval"]
    err = cli_error(eval_cli.main, args, monkeypatch, capsys)
    assert err.startswith("error: fast: model 0 of the batch, run 0: dopri5: the step size would fall below dt_min = 5 at t = 0"), err
    assert not (tmp_path / "eval/results.json").exists()


def test_nca_eval_and_nca_study_run_the_exact_flow(tmp_path, textures_dir, monkeypatch, capsys):
    paths = [_export(tmp_path, active_model(seed=k), f"t{k}-{solver}", texture, solver)
             for k, (texture, solver) in enumerate([("bubbly_0101.jpg", "euler"), ("bubbly_0101.jpg", "rk4"), ("dotted_0201.jpg", "euler"), ("dotted_0201.jpg", "rk4")])]  # fmt: skip
    monkeypatch.setattr(sys, "argv", ["nca-eval", paths[0], *TINY, "--solvers", "dopri5", "--rtol", "1e-4", "--atol", "1e-7", "--textures-dir", str(textures_dir), "--out", str(tmp_path / "e")])
    eval_cli.main()
    assert "1 runs, 0 diverged" in capsys.readouterr().out
    rows = read_results(tmp_path / "e")
    assert [(r["test_solver"], r["dt"], r["rtol"], r["atol"]) for r in rows] == [("dopri5", None, 1e-4, 1e-7)]
    argv = ["nca-study", "--preset", "smoke", "--models", *paths, "--test-solvers", "euler", "dopri5", "--rtol", "1e-4", "--textures-dir", str(textures_dir),
            "--out", str(tmp_path / "study"), "--no-progress", "--device", "cpu"]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    study_cli.main()
    md = (tmp_path / "study/tables.md").read_text()
    assert "## The exact flow" in md and "exact dopri5" in md
    exact = (tmp_path / "study/exact_flow.csv").read_text().splitlines()
    assert exact[0] == "train,test,rtol,atol,convergence,runs_ok,loss,std,n,dt median,dt min,dt max,steps median,rejected share"
    assert [line.split(",")[:4] for line in exact[1:]] == [["euler", "dopri5", "0.0001", "1e-06"], ["rk4", "dopri5", "0.0001", "1e-06"]]
    assert (tmp_path / "study/table2_convergence.csv").read_text().splitlines()[0].endswith(",exact dopri5")
    assert (tmp_path / "study/textures.png").is_file()


# --- Tables --------------------------------------------------------------------------------------


def _rows_with_exact_flow():
    from test_study import synthetic_rows

    rows = synthetic_rows()
    for t in range(8):
        for tr, offset in (("euler", 0.5), ("rk4", 0.0)):
            for run in range(3):
                diverged = tr == "euler" and t == 0
                rows.append({
                    "model": f"t{t}-{tr}", "texture": f"t{t}", "train_solver": tr, "train_dt": 1.0, "test_solver": "dopri5", "dt": None, "run": run,
                    "seed": run, "steps": 100 + run, "diverged": diverged, "diverged_time": 3.0 if diverged else None,
                    "score": None if diverged else 1.0 + 0.3 * t + offset, "max_abs": 1.0, "rtol": 1e-3, "atol": 1e-6,
                    "rejected_steps": run, "dt_median": 0.5 + 0.1 * run + (0.5 if tr == "rk4" else 0.0), "dt_min": 0.05, "dt_max": 2.0 + t,
                })  # fmt: skip
    return rows


def test_the_exact_flow_table_and_columns():
    rows = _rows_with_exact_flow()
    exact = aggregate_exact(rows)
    table = {r["train"]: r for r in exact_flow_table(exact)}
    assert table["euler"]["convergence"] == 7 / 8 and table["euler"]["runs_ok"] == "21/24"
    assert table["rk4"]["convergence"] == 1.0
    assert table["rk4"]["loss"] == pytest.approx(np.mean([1.0 + 0.3 * t for t in range(8)]))
    assert table["rk4"]["dt median"] == pytest.approx(1.1) and table["rk4"]["dt min"] == 0.05 and table["rk4"]["dt max"] == 9.0
    assert table["euler"]["dt max"] == 9.0 and table["euler"]["n"] == 7
    assert table["rk4"]["steps median"] == 101 and table["rk4"]["rejected share"] == pytest.approx(24 / (24 + 2424))
    points = aggregate(rows)
    assert all(k[2] != "dopri5" for k in points), "adaptive rows stay out of the dt tables"
    ii = {(r["train"], r["test"]): r for r in convergence_table(points, axes(points), exact)}
    assert ii[("euler", "rk4")]["exact dopri5"] == 7 / 8 and ii[("rk4", "euler")]["exact dopri5"] == 1.0
    iii = {(r["train"], r["test"]): r for r in loss_table(points, axes(points), exact)}
    assert iii[("rk4", "rk4")]["exact dopri5"] == pytest.approx(table["rk4"]["loss"])
    per_texture = {(r["texture"], r["train"]): r for r in per_texture_table(points, axes(points), exact)}
    assert per_texture[("t0", "euler")]["exact dopri5"] == "diverged 3/3"
    assert per_texture[("t3", "rk4")]["exact dopri5"] == pytest.approx(1.9)


def test_tables_without_adaptive_rows_are_unchanged(tmp_path):
    from test_study import synthetic_rows

    rows = synthetic_rows()
    points = aggregate(rows)
    plain = convergence_table(points, axes(points))
    assert convergence_table(points, axes(points), aggregate_exact(rows)) == plain
    assert list(plain[0]) == ["train", "test", "dt=1", "runs_ok dt=1", "dt=0.1", "runs_ok dt=0.1"]
    write_tables(rows, tmp_path / "plain")
    write_tables(_rows_with_exact_flow(), tmp_path / "exact")
    assert not (tmp_path / "plain/exact_flow.csv").exists() and "exact" not in (tmp_path / "plain/tables.md").read_text()
    md = (tmp_path / "exact/tables.md").read_text()
    assert "## The exact flow" in md and "| euler | dopri5 | 0.001 |" in md
    assert md.splitlines()[:4] == (tmp_path / "plain/tables.md").read_text().splitlines()[:4], "the same header"


def test_only_adaptive_solvers_still_make_tables(tmp_path):
    rows = [r for r in _rows_with_exact_flow() if r["dt"] is None]
    tables = write_tables(rows, tmp_path)
    assert len(tables["exact_flow"]) == 2 and tables["table2_convergence"] == []
    assert (tmp_path / "exact_flow.csv").is_file() and not (tmp_path / "loss_vs_dt.png").exists()


def test_the_tables_merge_a_fixed_step_and_an_exact_flow_evaluation(tmp_path):
    """nca-study --from-eval A B: the fixed-step points of one nca-eval output and the exact flow of
    another make one set of tables, the same as from their rows together; overlapping outputs are refused."""
    from nca_lab.study import tables_from_results

    rows = _rows_with_exact_flow()
    write_results([r for r in rows if r["dt"] is not None], tmp_path / "fixed")
    write_results([r for r in rows if r["dt"] is None], tmp_path / "exact")
    merged = tables_from_results([tmp_path / "fixed", tmp_path / "exact"], tmp_path / "merged")
    assert merged == write_tables(rows, tmp_path / "together")
    assert len(merged["exact_flow"]) == 2 and merged["table2_convergence"][0]["exact dopri5"] is not None
    with pytest.raises(ValueError, match="overlap: t0-euler under dopri5"):
        tables_from_results([tmp_path / "exact", tmp_path / "exact"], tmp_path / "twice")


# --- The golden fixture for the TypeScript engines -----------------------------------------------


def test_the_committed_adaptive_fixtures_are_what_the_generator_writes(tmp_path):
    from nca_lab.fixtures import write_adaptive_fixtures

    committed = REPO / "tests/fixtures"
    # From the committed copy of the model, so a later re-export of the shipped model cannot change it.
    write_adaptive_fixtures(tmp_path, source=committed / "golden-adaptive")
    assert json.loads((tmp_path / "adaptive.json").read_text()) == json.loads((committed / "adaptive.json").read_text())
    new, old = (json.loads((d / "golden-adaptive/golden.json").read_text()) for d in (tmp_path, committed))
    assert new["initial"] == old["initial"] and len(new["cases"]) == len(old["cases"]) == 3
    for a, b in zip(new["cases"], old["cases"]):
        assert (a["solver"], a["rtol"], a["atol"], a["evaluations"]) == (b["solver"], b["rtol"], b["atol"], b["evaluations"])
        assert [len(s["rejected"]) for s in a["steps"]] == [len(s["rejected"]) for s in b["steps"]]
        # float32 all through, and torch's CPU kernels sum in another order on another instruction
        # set: on an AVX-512 machine the error estimate (a small difference of large sums) moves by
        # up to 9e-5 relative, and each next dt follows it (dt ~ error^(-1/5)), by up to 2e-5. So
        # the steps match to 1e-4 relative and the states to 1e-5; the counts above match exactly.
        assert [s["dt"] for s in a["steps"]] == pytest.approx([s["dt"] for s in b["steps"]], rel=1e-4)
        x, y = (np.frombuffer(base64.b64decode(c["state"]), "<f4") for c in (a, b))
        assert np.abs(x - y).max() < 1e-5
    assert sum(len(s["rejected"]) for s in old["cases"][2]["steps"]) >= 1, "the forced first step is rejected"


def test_the_golden_adaptive_rollout_replays_with_fixed_steps():
    # What the TypeScript engines do: the recorded accepted dts, one embedded step each, give the
    # recorded states (the adaptive controller is then only needed to choose the dts).
    from nca_lab.checkpoint_import import load_any_model

    folder = REPO / "tests/fixtures/golden-adaptive"
    golden = json.loads((folder / "golden.json").read_text())
    model, _ = load_any_model(str(folder / "model.json"), device="cpu")
    initial = torch.from_numpy(np.frombuffer(base64.b64decode(golden["initial"]), "<f4").copy()).view(1, 12, golden["height"], golden["width"])
    for case in golden["cases"]:
        pair, s = EMBEDDED_PAIRS[case["solver"]], initial.clone()
        with torch.no_grad():
            for step in case["steps"]:
                s_new, error, _ = embedded_step(lambda _t, y: model.field(y), s, 0.0, step["dt"], pair)
                # The estimate is a small difference of large sums: rounding moves it by about 1e-4 relative.
                assert error_norm(error, s, s_new, case["rtol"], case["atol"]).item() == pytest.approx(step["error"], rel=1e-2)
                s = s_new
                assert s.double().mean().item() == pytest.approx(step["mean"], abs=1e-6)
        state = np.frombuffer(base64.b64decode(case["state"]), "<f4")
        assert np.abs(s.numpy().ravel() - state).max() < 1e-5


def test_fixture_readme_documents_the_adaptive_files():
    text = (REPO / "tests/fixtures/README.md").read_text()
    assert "adaptive.json" in text and "golden-adaptive/" in text
