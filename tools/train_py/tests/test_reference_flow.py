"""The reference-flow validation (nca_lab/reference_flow.py, nca_lab/trajectories.py): the
selection rule on synthetic losses, the discretisation gaps, and the trajectories on a small
model where the answers are known (integrators converge to one another as they are refined)."""

import csv
import math
import subprocess
import sys

import pytest

from conftest import active_model
from nca_lab.reference_flow import choose_reference, discretisation_gaps, gap_tests, model_losses, validation_table
from nca_lab.trajectories import Setting, compare_to_reference, parse_setting, sample_times, separated_at, states_at

LOOSE, MID, TIGHT = Setting("dopri5", rtol=1e-3, atol=1e-6), Setting("dopri5", rtol=1e-4, atol=1e-7), Setting("dopri5", rtol=1e-5, atol=1e-8)


def _rows(model, texture, train, setting: Setting, scores, diverged=()):
    return [
        {"model": model, "texture": texture, "train_solver": train, "test_solver": setting.solver, "dt": setting.dt,
         "rtol": setting.rtol, "atol": setting.atol, "run": r, "steps": 100 + r, "rejected_steps": r, "diverged": r in diverged,
         "score": None if r in diverged else s}
        for r, s in enumerate(scores)
    ]  # fmt: skip


def _losses(rows):
    return {s.label: model_losses(rows, s) for s in (LOOSE, MID, TIGHT)}


def test_the_reference_is_the_loosest_tolerance_that_agrees_with_the_next_within_the_run_spread():
    # Runs spread with sd 0.1 at every setting. Model b moves by 0.3 from 1e-3 to 1e-4 (3 sd:
    # 1e-3 is not converged), then by 0.01 (agrees): the reference is 1e-4.
    spread = [-0.1, 0.0, 0.1, 0.0]  # sample sd 0.0816
    rows = []
    for m, means in (("a", (1.0, 1.01, 1.0)), ("b", (2.0, 2.3, 2.31))):
        for s, mean in zip((LOOSE, MID, TIGHT), means):
            rows += _rows(m, m, "euler", s, [mean + d for d in spread])
    chosen, steps = choose_reference(_losses(rows), [LOOSE.label, MID.label, TIGHT.label])
    assert chosen == MID.label
    assert [(s["agree"], s["models"]) for s in steps] == [(1, 2), (2, 2)]
    assert steps[0]["worst model"] == "b" and steps[0]["largest |diff| / sd"] == pytest.approx(0.3 / 0.0816497, rel=1e-4)


def test_a_ladder_that_never_agrees_falls_back_on_its_tightest_setting_and_says_so():
    rows = []
    for s, mean in zip((LOOSE, MID, TIGHT), (1.0, 1.5, 2.0)):
        rows += _rows("a", "a", "euler", s, [mean - 0.01, mean + 0.01])
    chosen, steps = choose_reference(_losses(rows), [LOOSE.label, MID.label, TIGHT.label])
    assert chosen == TIGHT.label and "no step of the ladder agreed" in steps[-1]["next tighter"]


def test_a_diverged_run_never_agrees():
    rows = _rows("a", "a", "euler", LOOSE, [1.0, 1.0]) + _rows("a", "a", "euler", MID, [1.0, 1.0], diverged=(1,)) + _rows("a", "a", "euler", TIGHT, [1.0, 1.1])
    chosen, steps = choose_reference(_losses(rows), [LOOSE.label, MID.label, TIGHT.label])
    # 1e-4 has a diverged run, so its mean is NaN: neither 1e-3 nor 1e-4 itself can agree with a neighbour.
    assert [s["agree"] for s in steps[:2]] == [0, 0] and chosen == TIGHT.label


def test_discretisation_gaps_and_their_paired_tests():
    train, ref = [], []
    for i, t in enumerate("abcdef"):
        for solver, gap in (("euler", 0.10 + 0.01 * i), ("rk4", -0.01 * i)):
            m = f"{t}-{solver}"
            train += _rows(m, t, solver, Setting(solver, dt=1.0), [1.0 + gap] * 2)
            ref += _rows(m, t, solver, MID, [1.0] * 2)
    gaps = discretisation_gaps(train, ref, MID)
    assert len(gaps) == 12 and next(g for g in gaps if g["model"] == "c-euler")["gap"] == pytest.approx(0.12)
    (row,) = gap_tests(gaps)
    assert (row["A (train)"], row["B (train)"], row["n"]) == ("euler", "rk4", 6)
    assert row["p"] == pytest.approx(0.03125) and row["p_holm"] == pytest.approx(0.03125) and row["direction"] == "B lower"


def test_validation_table_joins_losses_steps_and_trajectories():
    rows = _rows("a", "a", "heun", MID, [1.0, 1.2, 1.4])
    traj = [{"model": "a", "setting": MID.label, "t": float(t), "rms_diff": 1e-6 * t, "ref_rms": 0.1} for t in range(1, 51)]
    (row,) = validation_table(rows, [MID], traj)
    assert row["loss"] == pytest.approx(1.2) and row["sd"] == pytest.approx(0.2) and row["steps"] == 101 and row["rejected"] == 1
    assert row["rms diff t=10"] == pytest.approx(1e-5) and row["rms diff max"] == pytest.approx(5e-5)
    assert row["separated (>0.1 state rms) at"] == "not by t=50"
    (untraced,) = validation_table(_rows("b", "b", "heun", MID, [1.0, 1.1]), [MID], traj)
    assert math.isnan(untraced["rms diff max"]) and untraced["separated (>0.1 state rms) at"] == "-"  # the same columns, empty


def test_separated_at_is_the_first_time_past_a_tenth_of_the_state_rms():
    rows = [{"t": t, "rms_diff": 0.002 * t, "ref_rms": 0.1} for t in (1.0, 2.0, 5.0, 6.0, 7.0)]
    assert separated_at(rows) == 6.0
    assert separated_at([{"t": 1.0, "rms_diff": math.nan, "ref_rms": 0.1}]) == 1.0  # a NaN state has separated


def test_trajectories_converge_as_the_integrators_are_refined():
    """On one small model, from the same seeds: RK4 at dt 0.05 lies closer to tight dopri5 than
    RK4 at dt 0.5 does, by about RK4's order (2^4 per halving; 10^4 here, allowing for rounding),
    and dopri5's own error shrinks with its tolerance."""
    model = active_model(seed=3, scale=0.2)
    ref = Setting("dopri5", rtol=1e-6, atol=1e-9)
    rows = compare_to_reference(model, [Setting("rk4", dt=0.5), Setting("rk4", dt=0.05), LOOSE, MID], ref, seed=7, runs=2, size=16, until=4.0)
    final = {r["setting"]: r["rms_diff"] for r in rows if r["t"] == 4.0}
    assert final["rk4 dt=0.5"] > 100 * final["rk4 dt=0.05"]
    assert final["dopri5 rtol=0.001"] > final["dopri5 rtol=0.0001"]
    assert all(r["ref_rms"] > 0 for r in rows)


def test_a_fixed_step_that_misses_the_sample_times_is_refused():
    with pytest.raises(ValueError, match="does not land on the sample time"):
        states_at(active_model(), Setting("euler", dt=0.3), seed=0, runs=1, size=16, times=sample_times(1.0, 1.0))


@pytest.mark.parametrize(("text", "error"), [("rk5:0.1", "unknown solver"), ("rk4", "SOLVER:DT"), ("dopri5:1e-3", "SOLVER:RTOL:ATOL"),
                                              ("rk4:-1", "positive"), ("rk4:x", "could not convert")])  # fmt: skip
def test_bad_settings_are_named(text, error):
    with pytest.raises(ValueError, match=error):
        parse_setting(text)
    assert parse_setting("dopri5:1e-4:1e-7") == MID and parse_setting("rk4:0.05") == Setting("rk4", dt=0.05)


def test_cli_writes_trajectories_and_resumes_from_its_cache(tmp_path):
    model = active_model(seed=1, scale=0.1)
    folder = tmp_path / "m"
    from nca_lab.model_format import export_model_folder

    export_model_folder(model, folder, {"texture": "bubbly_0101.jpg", "solver": "heun", "dt": 1.0})
    cmd = [sys.executable, "-m", "nca_lab", "trajectories", str(folder), "--out", str(tmp_path / "out"), "--settings", "rk4:0.5", "dopri5:1e-3:1e-6",
           "--reference", "rk4:0.1", "--until", "2", "--runs", "1", "--size", "16", "--no-progress"]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True)
    with open(tmp_path / "out" / "trajectories.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["model"], r["texture"], r["train_solver"], r["setting"], r["t"]) for r in rows][:2] == [("m", "bubbly_0101", "heun", "rk4 dt=0.5", "1.0"), ("m", "bubbly_0101", "heun", "rk4 dt=0.5", "2.0")]
    partial = tmp_path / "out" / "partial" / "m.json"
    stamp = partial.stat().st_mtime_ns
    subprocess.run(cmd, check=True, capture_output=True)
    assert partial.stat().st_mtime_ns == stamp, "a finished model is read from the cache, not recomputed"
    bad = subprocess.run([*cmd[:-1], "--until", "0"], capture_output=True, text=True)
    assert bad.returncode == 2 and "error:" in bad.stderr
