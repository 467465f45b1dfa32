"""The pre-registered primary comparison (nca_lab/study_primary.py) and Holm's adjustment
(nca_lab/multiple_testing.py), on cases whose answers are known."""

import math

import numpy as np
import pytest
from scipy import stats

from nca_lab.multiple_testing import holm, with_holm
from nca_lab.study_primary import bootstrap_median_ci, cells, compare, primary_tables, reading


def test_bootstrap_ci_of_a_known_median_has_the_asymptotic_width():
    """Relative differences drawn from N(-0.1, 0.05): the median's CI holds -0.1 and is as wide
    as the median's asymptotic standard error says, 2 * 1.96 * sigma * sqrt(pi / 2) / sqrt(n)."""
    n, sigma = 400, 0.05
    d = np.random.default_rng(1).normal(-0.1, sigma, n)
    low, high, method = bootstrap_median_ci(np.ones(n), 1 + d)
    assert method == "BCa" and low < -0.1 < high
    assert high - low == pytest.approx(2 * 1.96 * sigma * math.sqrt(math.pi / 2) / math.sqrt(n), rel=0.25)


def test_bootstrap_ci_covers_the_true_median_about_95_percent_of_the_time():
    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(200):
        d = rng.standard_t(5, 30) * 0.02 - 0.05  # a symmetric, heavy-tailed distribution with median -0.05
        low, high, _ = bootstrap_median_ci(np.ones(30), 1 + d, resamples=999)
        hits += low <= -0.05 <= high
    assert 0.88 <= hits / 200 <= 0.99


def test_reading_follows_the_interval():
    assert reading(-0.2, -0.01) == "supports B lower"
    assert reading(0.01, 0.2) == "contradicts (A lower)"
    assert reading(-0.1, 0.1) == "inconclusive"
    assert reading(math.nan, 0.1) == "no interval"


def _rows(texture, train, model, scores, diverged=(), test="rk4", dt=0.1):
    return [
        {"model": model, "texture": texture, "train_solver": train, "test_solver": test, "dt": dt, "run": r,
         "diverged": r in diverged, "score": None if r in diverged else s}
        for r, s in enumerate(scores)
    ]  # fmt: skip


def test_cells_average_runs_within_a_model_then_models_within_a_cell():
    rows = _rows("t", "euler", "t-euler", [1.0, 3.0]) + _rows("t", "euler", "t-euler-seed1", [4.0, 4.0, 4.0, 4.0])
    cell = cells(rows)[("t", "euler", "rk4", 0.1)]
    assert cell.loss == pytest.approx(3.0)  # (2 + 4) / 2: each seed counts once, whatever its runs
    assert cell.models == ["t-euler", "t-euler-seed1"] and cell.runs == 6


def test_compare_pairs_textures_and_names_those_left_out():
    rows = []
    for i, t in enumerate(["a", "b", "c", "d", "e"]):
        rows += _rows(t, "euler", f"{t}-euler", [2.0, 2.0])
        rows += _rows(t, "rk4", f"{t}-rk4", [2.0 * (0.9 - 0.01 * i)] * 2, diverged=(1,) if t == "e" else ())
    res = compare(cells(rows))
    assert res["n"] == 4 and res["left_out"] == ["e (diverged)"] and res["b_lower"] == 4
    assert res["median_relative_diff"] == pytest.approx(np.median([-0.1, -0.11, -0.12, -0.13]))
    assert res["wilcoxon_p"] == pytest.approx(0.125)  # all four one way: the exact two-sided minimum at n = 4
    assert res["ci_high"] < 0 and res["reading"] == "supports B lower"
    assert compare(cells(rows), ["a", "z"])["left_out"] == ["z (not evaluated)"]


def test_holm_on_a_textbook_family():
    """Holm (1979) by hand: sorted p 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 gives 0.02, 0.03,
    0.06, 0.04, made monotone: 0.02, 0.03, 0.06, 0.06."""
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])  # capped at 1


def test_holm_leaves_non_tests_out_of_the_family():
    adjusted = holm([0.01, math.nan, 0.04])
    assert adjusted[0] == pytest.approx(0.02) and math.isnan(adjusted[1]) and adjusted[2] == pytest.approx(0.04)
    rows = with_holm([{"p": 0.01}, {"p": 0.02}])
    assert [r["p_holm"] for r in rows] == pytest.approx([0.02, 0.02])


def test_wilcoxon_at_eight_textures_cannot_survive_holm_over_more_than_six():
    """The docs' claim: the smallest two-sided p at n = 8 is 2 / 2^8 = 0.0078, and Holm multiplies
    the smallest p of a family of m by m, so it stays below 0.05 only for m <= 6."""
    p_min = stats.wilcoxon(np.arange(1, 9), np.zeros(8)).pvalue
    assert p_min == pytest.approx(2 / 256)
    assert holm([p_min] + [1.0] * 5)[0] < 0.05 < holm([p_min] + [1.0] * 6)[0]


def test_primary_tables_test_the_replicates_alone_and_then_all_seeds_averaged():
    first, replicates = [], []
    for t, gain in (("a", 0.1), ("b", 0.2), ("c", 0.3)):
        first += _rows(t, "euler", f"{t}-euler", [2.0]) + _rows(t, "rk4", f"{t}-rk4", [2.0 - gain])
        for s in (1, 2):  # the replicates go the other way
            replicates += _rows(t, "euler", f"{t}-euler-seed{s}", [2.0]) + _rows(t, "rk4", f"{t}-rk4-seed{s}", [2.0 + gain])
    summary, per_texture = primary_tables(first, replicates)
    by = {r["data"]: r for r in summary}
    assert by["first training run (exploratory)"]["median_relative_diff"] == pytest.approx(-0.1)
    assert by["seed replicates (confirmatory)"]["median_relative_diff"] == pytest.approx(0.1)
    assert by["seed replicates (confirmatory)"]["wilcoxon_p"] == pytest.approx(0.25)  # n = 3: the smallest two-sided p
    mixed = by["all training runs, seeds averaged (exploratory)"]
    assert mixed["median_relative_diff"] == pytest.approx(((2.0 - 0.2 + 2 * (2.0 + 0.2)) / 3 - 2.0) / 2.0)
    assert len(per_texture) == 9 and {r["models_rk4"] for r in per_texture if r["data"].startswith("all")} == {3}
    assert [r["data"] for r in primary_tables(first)[0]] == ["first training run (exploratory)"]
