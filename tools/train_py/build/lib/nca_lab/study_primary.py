"""The study's pre-registered primary comparison (docs/results/README.md, "Pre-registration"):
the paper's Table IV at dt 0.1, Euler-trained against RK4-trained models, both tested under RK4.

A cell is (texture, training solver, test solver, dt). Its loss is the mean over its models'
losses, each model's the mean over its test runs: with seed replicates, a cell's training seeds
are averaged, so a texture counts once however many models it has. A cell with a diverged run
(in any of its models) has no loss, and its texture leaves the comparison, named in `left_out`.

The effect size is the median over textures of d = (L_B - L_A) / L_A, the paired relative loss
difference (B = RK4-trained, A = Euler-trained: negative means B scores lower). Its 95%
confidence interval is a bootstrap over textures (scipy.stats.bootstrap, paired, BCa); where
BCa is undefined (the resample distribution of very few textures is degenerate) the percentile
interval is given and `ci_method` says so. The test is scipy's two-sided Wilcoxon signed-rank
test of L_B against L_A (exact for these sizes).
"""

from __future__ import annotations

import math
import warnings
from collections import defaultdict
from dataclasses import dataclass

import numpy as np
from scipy import stats

# The pre-registered comparison: (A, B) training solvers, the test solver and the dt.
PRIMARY = {"a": "euler", "b": "rk4", "test": "rk4", "dt": 0.1}
CI_LEVEL = 0.95
RESAMPLES = 9999
BOOTSTRAP_SEED = 0


@dataclass
class Cell:
    loss: float  # mean over models of each model's mean over runs; NaN when any run diverged
    models: list[str]  # the cell's models (one per training seed)
    diverged_runs: int
    runs: int


def runs_by_model(rows: list[dict]) -> dict[tuple[str, str, str, float, str], list[dict]]:
    """(texture, train_solver, test_solver, dt, model) -> that model's runs there, for the fixed-step rows."""
    by_model: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        if r.get("dt") is not None:
            by_model[(r["texture"], r["train_solver"], r["test_solver"], float(r["dt"]), r["model"])].append(r)
    return by_model


def cells(rows: list[dict]) -> dict[tuple[str, str, str, float], Cell]:
    """(texture, train_solver, test_solver, dt) -> Cell, for the fixed-step rows."""
    grouped: dict[tuple, list[tuple[str, list[dict]]]] = defaultdict(list)
    for (*key, model), rs in sorted(runs_by_model(rows).items()):
        grouped[tuple(key)].append((model, rs))
    out = {}
    for key, models in grouped.items():
        bad = sum(bool(r["diverged"]) for _, rs in models for r in rs)
        means = [float(np.mean([r["score"] for r in rs])) for _, rs in models] if bad == 0 else []
        out[key] = Cell(float(np.mean(means)) if means else math.nan, [m for m, _ in models], bad, sum(len(rs) for _, rs in models))
    return out


def _median_relative(la: np.ndarray, lb: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.median((lb - la) / la, axis=axis)


def bootstrap_median_ci(la: list[float], lb: list[float], level: float = CI_LEVEL, resamples: int = RESAMPLES, seed: int = BOOTSTRAP_SEED) -> tuple[float, float, str]:
    """The paired bootstrap CI of the median relative difference: (low, high, method)."""
    data = (np.asarray(la, float), np.asarray(lb, float))
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            # scipy warns, and returns NaN, where BCa's bias or acceleration cannot be computed.
            warnings.simplefilter("ignore", stats.DegenerateDataWarning)
            res = stats.bootstrap(data, _median_relative, paired=True, vectorized=True, confidence_level=level,
                                  n_resamples=resamples, method=method, rng=np.random.default_rng(seed))  # fmt: skip
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if math.isfinite(low) and math.isfinite(high):
            return low, high, method
    return math.nan, math.nan, "undefined"


def reading(low: float, high: float) -> str:
    """The pre-registered reading of the interval (negative: B, the RK4-trained models, lower)."""
    if not (math.isfinite(low) and math.isfinite(high)):
        return "no interval"
    return "supports B lower" if high < 0 else "contradicts (A lower)" if low > 0 else "inconclusive"


def compare(table: dict[tuple, Cell], textures: list[str] | None = None, a: str = PRIMARY["a"], b: str = PRIMARY["b"],
            test: str = PRIMARY["test"], dt: float = PRIMARY["dt"]) -> dict:  # fmt: skip
    """The primary comparison over `textures` (default: every texture with both cells): one
    summary dict, with a per-texture list under "textures"."""
    names = textures if textures is not None else sorted({k[0] for k in table})
    per, left_out = [], []
    for t in names:
        ca, cb = table.get((t, a, test, dt)), table.get((t, b, test, dt))
        if ca is None or cb is None or math.isnan(ca.loss) or math.isnan(cb.loss):
            why = "not evaluated" if ca is None or cb is None else "diverged"
            left_out.append(f"{t} ({why})")
            continue
        per.append({"texture": t, f"L_{a}": ca.loss, f"L_{b}": cb.loss, "relative_diff": (cb.loss - ca.loss) / ca.loss,
                    f"models_{a}": len(ca.models), f"models_{b}": len(cb.models)})  # fmt: skip
    res = {"comparison": f"{b}-trained vs {a}-trained under {test} at dt {dt:g}", "n": len(per), "left_out": left_out, "textures": per,
           "median_relative_diff": math.nan, "ci_low": math.nan, "ci_high": math.nan, "ci_method": "undefined",
           "wilcoxon_p": math.nan, "b_lower": sum(p["relative_diff"] < 0 for p in per), "reading": "no interval"}  # fmt: skip
    if not per:
        return res
    la, lb = [p[f"L_{a}"] for p in per], [p[f"L_{b}"] for p in per]
    res["median_relative_diff"] = float(_median_relative(np.array(la), np.array(lb)))
    if len(per) >= 2:
        res["ci_low"], res["ci_high"], res["ci_method"] = bootstrap_median_ci(la, lb)
        res["reading"] = reading(res["ci_low"], res["ci_high"])
    if any(x != y for x, y in zip(la, lb)):
        res["wilcoxon_p"] = float(stats.wilcoxon(lb, la, alternative="two-sided").pvalue)
    return res


def primary_tables(rows: list[dict], replicate_rows: list[dict] | None = None) -> tuple[list[dict], list[dict]]:
    """The primary comparison on each set of data the pre-registration names: the first training
    run of every texture (rows: seen before it was written, so exploratory); with replicate_rows
    (the seed replicates, never seen), the confirmatory test on them alone, and every seed of
    every texture with a cell's seeds averaged. Returns (one summary row per data set, one row
    per texture and data set)."""
    sets = [("first training run (exploratory)", rows)]
    if replicate_rows:
        sets += [("seed replicates (confirmatory)", replicate_rows), ("all training runs, seeds averaged (exploratory)", rows + replicate_rows)]
    summary, per_texture = [], []
    for label, data in sets:
        res = compare(cells(data))
        per_texture += [{"data": label, **t} for t in res.pop("textures")]
        summary.append({"data": label, **{k: ("; ".join(v) if isinstance(v, list) else v) for k, v in res.items()}})
    return summary, per_texture
