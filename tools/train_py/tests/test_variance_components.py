"""The seed replicates' variance components (nca_lab/variance_components.py) on data with known
components, and the seed spread on a case small enough to do by hand."""

import math

import numpy as np
import pytest

from nca_lab.variance_components import decompose, decomposition_table, replicated_textures, seed_spread, solver_differences


def _row(texture, train, model, score, test="rk4", dt=0.1, diverged=False):
    return {"texture": texture, "train_solver": train, "model": model, "test_solver": test, "dt": dt, "diverged": diverged, "score": None if diverged else score}


def simulated(textures=16, seeds=3, runs=4, var=(0.04, 0.01, 0.0025), effect=-0.05, rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    rows = []
    for t in range(textures):
        tex = rng.normal(0, math.sqrt(var[0]))
        for train, eff in (("euler", 0.0), ("rk4", effect)):
            for s in range(seeds):
                seed_effect = rng.normal(0, math.sqrt(var[1]))
                rows += [_row(f"t{t}", train, f"t{t}-{train}-seed{s}", math.exp(1 + tex + eff + seed_effect + rng.normal(0, math.sqrt(var[2])))) for _ in range(runs)]
    return rows


def test_the_mixed_model_recovers_known_components_and_effect():
    res = decompose(simulated(textures=40), "rk4", 0.1)
    assert res["converged"] and res["observations"] == 40 * 2 * 3 * 4 and res["models"] == 240
    assert res["var texture"] == pytest.approx(0.04, rel=0.5)
    assert res["var seed"] == pytest.approx(0.01, rel=0.35)
    assert res["var run"] == pytest.approx(0.0025, rel=0.15)
    assert abs(res["rk4 - euler (log)"] + 0.05) < 2.5 * res["rk4 - euler se"]
    assert res["share texture"] + res["share seed"] + res["share run"] == pytest.approx(1.0)


def test_a_diverged_run_drops_its_model_from_that_point_only():
    rows = simulated(textures=4)
    rows.append(_row("t0", "euler", "t0-euler-seed0", None, diverged=True))
    assert decompose(rows, "rk4", 0.1)["observations"] == 4 * 2 * 3 * 4  # the diverged run itself is out; its siblings stay
    (spread_euler, _) = seed_spread(rows)
    assert spread_euler["textures"] == 4


def test_seed_spread_by_hand():
    # Cell (a, euler): seeds' means 1.0, 1.2, 1.4 (sd 0.2); runs within each model differ by 0.1 (sd 0.0707).
    rows = []
    for s, m in enumerate((1.0, 1.2, 1.4)):
        rows += [_row("a", "euler", f"a-euler-seed{s}", m - 0.05), _row("a", "euler", f"a-euler-seed{s}", m + 0.05)]
    (row,) = seed_spread(rows)
    assert row["seed sd (median)"] == pytest.approx(0.2) and row["seed sd / loss (median)"] == pytest.approx(0.2 / 1.2)
    assert row["run sd (median)"] == pytest.approx(math.sqrt(0.005))


def test_solver_difference_against_single_seed_noise_by_hand():
    rows = []
    for train, means in (("euler", (1.0, 1.2)), ("rk4", (0.7, 0.9))):  # each cell's seed sd 0.1414; B - A = -0.3
        rows += [_row("a", train, f"a-{train}-seed{s}", m) for s, m in enumerate(means)]
    (row,) = solver_differences(rows)
    assert row["median B - A"] == pytest.approx(-0.3) and row["B lower on"] == 1
    assert row["median |B - A| / single-seed noise"] == pytest.approx(0.3 / 0.2)  # sqrt(2) x 0.1414 = 0.2
    assert row["textures where |B - A| > single-seed noise"] == 1


def test_replicated_textures_are_those_with_several_models_in_a_cell():
    rows = [_row("a", "euler", "a-euler", 1.0), _row("a", "euler", "a-euler-seed1", 1.0), _row("b", "euler", "b-euler", 1.0)]
    assert replicated_textures(rows) == ["a"]


def test_decomposition_table_has_one_row_per_test_point():
    rows = simulated(textures=3) + [{**r, "dt": 1.0} for r in simulated(textures=3, rng_seed=1)]
    table = decomposition_table(rows)
    assert [(r["test"], r["dt"]) for r in table] == [("rk4", 1.0), ("rk4", 0.1)]
