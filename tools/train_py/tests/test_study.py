import math
import time

import numpy as np
import pytest

from nca_lab.study import run_study, write_tables
from nca_lab.study_tables import aggregate, axes, convergence_table, loss_table, per_texture_table, wilcoxon_pair, wilcoxon_tables


def synthetic_rows(n_textures=8):
    """RK4-trained models score 0.5 lower than Euler-trained ones everywhere; Euler-trained models
    diverge at dt = 1 under RK4 testing on the first two textures."""
    rng = np.random.default_rng(0)
    rows = []
    for t in range(n_textures):
        base = 1.0 + 0.3 * t
        for tr, offset in (("euler", 0.5), ("rk4", 0.0)):
            for te in ("euler", "rk4"):
                for dt in (1.0, 0.1):
                    for run in range(3):
                        diverged = tr == "euler" and te == "rk4" and dt == 1.0 and t < 2
                        score = None if diverged else base + offset + 0.01 * rng.standard_normal()
                        rows.append({"model": f"t{t}-{tr}", "texture": f"t{t}", "train_solver": tr, "train_dt": 1.0, "test_solver": te, "dt": dt,
                                     "run": run, "seed": run, "steps": 1, "diverged": diverged, "diverged_time": 1.0 if diverged else None, "score": score, "max_abs": 1.0})
    return rows


def test_convergence_ratio_counts_textures():
    points = aggregate(synthetic_rows())
    table = {(r["train"], r["test"]): r for r in convergence_table(points, axes(points))}
    assert table[("euler", "rk4")]["dt=1"] == 6 / 8
    assert table[("euler", "rk4")]["dt=0.1"] == 1.0
    assert table[("rk4", "euler")]["dt=1"] == 1.0
    assert table[("euler", "rk4")]["runs_ok dt=1"] == "18/24"


def test_loss_table_means_over_converged_textures():
    points = aggregate(synthetic_rows())
    table = {(r["train"], r["test"]): r for r in loss_table(points, axes(points))}
    expected = np.mean([1.0 + 0.3 * t for t in range(8)])
    assert math.isclose(table[("rk4", "rk4")]["dt=1"], expected, abs_tol=0.02)
    assert table[("euler", "rk4")]["n dt=1"] == 6


def test_per_texture_table_names_each_models_divergence_and_loss():
    points = aggregate(synthetic_rows())
    table = {(r["texture"], r["train"]): r for r in per_texture_table(points, axes(points))}
    assert len(table) == 16
    assert table[("t0", "euler")]["rk4 dt=1"] == "diverged 3/3"
    assert table[("t2", "euler")]["rk4 dt=1"] == pytest.approx(1.0 + 0.3 * 2 + 0.5, abs=0.02)
    assert table[("t1", "rk4")]["euler dt=0.1"] == pytest.approx(1.3, abs=0.02)
    assert list(table[("t0", "rk4")]) == ["texture", "train", "euler dt=1", "euler dt=0.1", "rk4 dt=1", "rk4 dt=0.1"]


def test_wilcoxon_finds_the_planted_difference_and_its_direction():
    points = aggregate(synthetic_rows())
    iv = wilcoxon_tables(points, axes(points))["table4_train_solvers"]
    row = next(r for r in iv if r["test"] == "euler" and r["dt"] == 1.0)
    assert row["A (train)"] == "euler" and row["B (train)"] == "rk4"
    assert row["n"] == 8 and row["p"] < 0.01 and row["direction"] == "B lower" and math.isclose(row["median_diff"], 0.5, abs_tol=0.05)
    dropped = next(r for r in iv if r["test"] == "rk4" and r["dt"] == 1.0)
    assert dropped["n"] == 6, "pairs with a diverged side are left out"


def test_wilcoxon_against_scipy_directly():
    from scipy.stats import wilcoxon

    a, b = [1.0, 2.0, 3.5, 4.0, 5.5, 2.2], [1.5, 2.1, 3.0, 4.8, 6.0, 2.9]
    assert math.isclose(wilcoxon_pair(a, b)["p"], wilcoxon(a, b).pvalue)
    assert wilcoxon_pair([1.0, 2.0], [1.0, 2.0])["direction"] == "identical"
    assert wilcoxon_pair([math.nan], [1.0])["n"] == 0


def test_tables_written_as_markdown_csv_and_plots(tmp_path):
    write_tables(synthetic_rows(), tmp_path)
    md = (tmp_path / "tables.md").read_text()
    for title in ("primary comparison", "Table II", "Table III", "Table III per texture", "Table IV", "Table V", "Table VI", "p_holm"):
        assert title in md
    for name in ("table2_convergence", "table3_loss", "table3_per_texture", "table4_train_solvers", "table5_test_solvers", "table6_step_sizes"):
        assert (tmp_path / f"{name}.csv").stat().st_size > 50
    assert (tmp_path / "loss_vs_dt.png").stat().st_size > 1000


def test_smoke_pipeline_end_to_end(textures_dir, tmp_path):
    t0 = time.perf_counter()
    res = run_study("smoke", textures_dir, tmp_path / "study", progress=False)
    elapsed = time.perf_counter() - t0
    rows = res["rows"]
    # 2 textures x 3 training solvers, each tested with 3 solvers x 2 dt x 2 runs
    assert len(rows) == 2 * 3 * 3 * 2 * 2
    assert {r["train_solver"] for r in rows} == {"euler", "heun", "rk4"}
    assert all(r["diverged"] or (r["score"] is not None and r["score"] > 0) for r in rows)
    for f in ("tables.md", "table2_convergence.csv", "loss_vs_dt.png", "textures.png", "eval/results.csv", "timings.json"):
        assert (tmp_path / "study" / f).is_file(), f
    assert len(list((tmp_path / "study/models").glob("*/export/model.json"))) == 6
    # A rerun reuses the trained models and the evaluation.
    t1 = time.perf_counter()
    again = run_study("smoke", textures_dir, tmp_path / "study", progress=False)
    assert again["rows"] == rows
    assert time.perf_counter() - t1 < elapsed
    print(f"smoke pipeline: {elapsed:.1f} s, rerun {time.perf_counter() - t1:.1f} s")


def test_unknown_preset(textures_dir, tmp_path):
    with pytest.raises(ValueError, match="unknown preset"):
        run_study("huge", textures_dir, tmp_path)


def test_replicates_and_the_reference_ladder_add_their_tables(tmp_path):
    rows = synthetic_rows()
    replicates = [{**r, "model": r["model"] + "-seed1", "score": r["score"] and r["score"] + 0.01} for r in rows if r["texture"] in ("t0", "t1", "t2")]
    ladder = []
    for r in rows:
        if r["test_solver"] == "rk4" and r["dt"] == 1.0 and r["score"] is not None:
            for rtol, shift in ((1e-3, 0.05), (1e-4, 0.0), (1e-5, 0.0)):
                ladder.append({**r, "test_solver": "dopri5", "dt": None, "rtol": rtol, "atol": rtol * 1e-3, "score": r["score"] + shift,
                               "rejected_steps": 1, "dt_median": 0.5, "dt_min": 0.1, "dt_max": 1.0})  # fmt: skip
    tables = write_tables(rows, tmp_path, replicate_rows=replicates, reference_rows=ladder)
    assert [r["data"] for r in tables["primary"]][1] == "seed replicates (confirmatory)"
    assert {r["test"] for r in tables["variance_components"]} == {"euler", "rk4"}
    chosen = [r["setting"] for r in tables["reference_ladder"] if r["chosen"]]
    assert chosen == ["dopri5 rtol=0.0001"], "1e-3 sits 0.05 off, far outside the runs' spread of 0.01"
    assert len(tables["discretisation_gap"]) == 16 - 2  # the two models whose runs diverged under RK4 at dt 1 have no reference rows
    for name in ("primary", "seed_spread", "solver_vs_seed", "variance_components", "reference_ladder", "reference_validation", "discretisation_gap_tests"):
        assert (tmp_path / f"{name}.csv").stat().st_size > 50
