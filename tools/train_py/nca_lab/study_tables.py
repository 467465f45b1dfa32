"""Tables II-VI of the seed paper from evaluation rows.

Aggregation: a texture's score at a (train solver, test solver, dt) point is the mean of its
runs' scores; the texture counts as *diverged* there when any of its runs diverged (a
conservative reading of "the state overflows"). Table II is the share of textures that did not
diverge. Wilcoxon signed-rank tests (scipy.stats.wilcoxon, two-sided) pair textures; a pair
where either side diverged has no score and is left out, so `n` says how many pairs remained.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from itertools import combinations

import numpy as np
from scipy import stats

SOLVER_ORDER = ["euler", "heun", "midpoint", "ralston", "ssprk3", "rk4"]


def _order(names) -> list:
    return sorted(set(names), key=lambda s: (SOLVER_ORDER.index(s) if s in SOLVER_ORDER else 99, str(s)))


@dataclass
class Point:
    score: float  # mean over runs, NaN when diverged
    diverged: bool
    runs: int
    diverged_runs: int


def aggregate(rows: list[dict]) -> dict[tuple[str, str, str, float], Point]:
    """(texture, train_solver, test_solver, dt) -> Point."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r["texture"], r["train_solver"], r["test_solver"], float(r["dt"]))].append(r)
    out = {}
    for key, rs in groups.items():
        bad = sum(bool(r["diverged"]) for r in rs)
        scores = [r["score"] for r in rs if not r["diverged"] and r["score"] is not None]
        out[key] = Point(float(np.mean(scores)) if bad == 0 and scores else math.nan, bad > 0, len(rs), bad)
    return out


@dataclass
class Axes:
    textures: list[str]
    train: list[str]
    test: list[str]
    dts: list[float]


def axes(points: dict) -> Axes:
    return Axes(
        sorted({k[0] for k in points}),
        _order(k[1] for k in points),
        _order(k[2] for k in points),
        sorted({k[3] for k in points}, reverse=True),
    )


def points_at(points: dict, ax: Axes, tr: str, te: str, dt: float) -> list[Point]:
    """The textures' points at one (train solver, test solver, dt), where evaluated."""
    return [points[(t, tr, te, dt)] for t in ax.textures if (t, tr, te, dt) in points]


def converged_scores(points: dict, ax: Axes, tr: str, te: str, dt: float) -> list[float]:
    return [p.score for p in points_at(points, ax, tr, te, dt) if not math.isnan(p.score)]


def _pair_table(points: dict, ax: Axes, cells) -> list[dict]:
    """One row per (train, test) pair; cells(points_at_dt) gives that row's columns for one dt."""
    rows = []
    for tr in ax.train:
        for te in ax.test:
            row = {"train": tr, "test": te}
            for dt in ax.dts:
                row.update({f"{name}dt={dt:g}": v for name, v in cells(points_at(points, ax, tr, te, dt)).items()})
            rows.append(row)
    return rows


def convergence_table(points: dict, ax: Axes) -> list[dict]:
    """Table II: share of textures that do not diverge, per train-test pair and dt."""

    def cells(ps: list[Point]) -> dict:
        return {
            "": sum(not p.diverged for p in ps) / len(ps) if ps else math.nan,
            "runs_ok ": f"{sum(p.runs - p.diverged_runs for p in ps)}/{sum(p.runs for p in ps)}",
        }

    return _pair_table(points, ax, cells)


def loss_table(points: dict, ax: Axes) -> list[dict]:
    """Table III-style: mean (and std) over converged textures of the texture scores."""

    def cells(ps: list[Point]) -> dict:
        s = [p.score for p in ps if not math.isnan(p.score)]
        return {"": float(np.mean(s)) if s else math.nan, "std ": float(np.std(s)) if s else math.nan, "n ": len(s)}

    return _pair_table(points, ax, cells)


def wilcoxon_pair(a: list[float], b: list[float]) -> dict:
    """Paired two-sided Wilcoxon signed-rank test of a vs b (NaN pairs dropped)."""
    pairs = [(x, y) for x, y in zip(a, b) if not (math.isnan(x) or math.isnan(y))]
    n = len(pairs)
    diff = np.array([x - y for x, y in pairs])
    res = {"n": n, "median_diff": float(np.median(diff)) if n else math.nan, "statistic": math.nan, "p": math.nan}
    if n == 0 or not np.any(diff != 0):
        res["direction"] = "no pairs" if n == 0 else "identical"
        return res
    w = stats.wilcoxon([x for x, _ in pairs], [y for _, y in pairs], alternative="two-sided")
    res.update(statistic=float(w.statistic), p=float(w.pvalue))
    res["direction"] = "A lower" if res["median_diff"] < 0 else "B lower" if res["median_diff"] > 0 else "tied median"
    return res


def _scores(points: dict, ax: Axes, tr: str, te: str, dt: float) -> list[float]:
    return [points[(t, tr, te, dt)].score if (t, tr, te, dt) in points else math.nan for t in ax.textures]


def wilcoxon_tables(points: dict, ax: Axes) -> dict[str, list[dict]]:
    """Table IV (training solvers paired at a fixed test solver and dt), V (test solvers paired at a
    fixed training solver and dt) and VI (step sizes paired at a fixed train-test pair)."""
    iv, v, vi = [], [], []
    for te in ax.test:
        for dt in ax.dts:
            for a, b in combinations(ax.train, 2):
                iv.append({"test": te, "dt": dt, "A (train)": a, "B (train)": b, **wilcoxon_pair(_scores(points, ax, a, te, dt), _scores(points, ax, b, te, dt))})
    for tr in ax.train:
        for dt in ax.dts:
            for a, b in combinations(ax.test, 2):
                v.append({"train": tr, "dt": dt, "A (test)": a, "B (test)": b, **wilcoxon_pair(_scores(points, ax, tr, a, dt), _scores(points, ax, tr, b, dt))})
    for tr in ax.train:
        for te in ax.test:
            for a, b in combinations(ax.dts, 2):
                vi.append({"train": tr, "test": te, "A (dt)": a, "B (dt)": b, **wilcoxon_pair(_scores(points, ax, tr, te, a), _scores(points, ax, tr, te, b))})
    return {"table4_train_solvers": iv, "table5_test_solvers": v, "table6_step_sizes": vi}


def _fmt(v) -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        return f"{v:.3g}" if abs(v) < 1e-3 and v != 0 else f"{v:.3f}"
    return str(v)


def to_markdown(rows: list[dict], columns: list[str] | None = None) -> str:
    if not rows:
        return "(empty)\n"
    cols = columns or list(rows[0])
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    lines += ["| " + " | ".join(_fmt(r.get(c)) for c in cols) + " |" for r in rows]
    return "\n".join(lines) + "\n"
