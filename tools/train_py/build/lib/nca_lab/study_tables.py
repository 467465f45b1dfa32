"""Tables II-VI of the seed paper from evaluation rows.

Aggregation: a texture's score at a (train solver, test solver, dt) point is the mean of its
runs' scores; the texture counts as *diverged* there when any of its runs diverged (a
conservative reading of "the state overflows"). Table II is the share of textures that did not
diverge. Wilcoxon signed-rank tests (scipy.stats.wilcoxon, two-sided) pair textures; a pair
where either side diverged has no score and is left out, so `n` says how many pairs remained.
per_texture_table lays Table III out texture by texture, divergences named.

The exact flow: rows of adaptive test solvers (bs3, dopri5; dt None) are aggregated apart
(aggregate_exact), per (texture, training solver, test solver, rtol, atol), the same way (mean
score, diverged when any run diverged). When there are any, Table II and III gain an "exact"
column per adaptive solver, the value of the row's training solver, and exact_flow_table gives
per training solver the convergence ratio, the loss and the step size the controller settled on.
With no adaptive rows every table is what it was.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from itertools import combinations

import numpy as np
from scipy import stats

from .multiple_testing import with_holm

SOLVER_ORDER = ["euler", "heun", "midpoint", "ralston", "ssprk3", "rk4", "bs3", "dopri5"]


def _order(names) -> list:
    return sorted(set(names), key=lambda s: (SOLVER_ORDER.index(s) if s in SOLVER_ORDER else 99, str(s)))


@dataclass
class Point:
    score: float  # mean over runs, NaN when diverged
    diverged: bool
    runs: int
    diverged_runs: int


def aggregate(rows: list[dict]) -> dict[tuple[str, str, str, float], Point]:
    """(texture, train_solver, test_solver, dt) -> Point, for the fixed-step test solvers."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        if r.get("dt") is None:  # an adaptive solver's row: aggregate_exact
            continue
        groups[(r["texture"], r["train_solver"], r["test_solver"], float(r["dt"]))].append(r)
    out = {}
    for key, rs in groups.items():
        bad = sum(bool(r["diverged"]) for r in rs)
        scores = [r["score"] for r in rs if not r["diverged"] and r["score"] is not None]
        out[key] = Point(float(np.mean(scores)) if bad == 0 and scores else math.nan, bad > 0, len(rs), bad)
    return out


@dataclass
class ExactPoint:
    """One texture under an adaptive test solver: Point's fields plus its runs' step records."""

    score: float  # mean over runs, NaN when diverged
    diverged: bool
    runs: int
    diverged_runs: int
    dt_medians: list[float]  # per converged run: the median accepted dt
    dt_min: float  # smallest accepted dt over the converged runs
    dt_max: float  # largest
    steps: list[int]  # per converged run: accepted steps
    rejected: list[int]  # per converged run: rejected steps


ExactKey = tuple[str, float, float]  # (test solver, rtol, atol)


def aggregate_exact(rows: list[dict]) -> dict[tuple[str, str, ExactKey], ExactPoint]:
    """(texture, train_solver, (test_solver, rtol, atol)) -> ExactPoint, for the adaptive test solvers."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        if r.get("dt") is None:
            groups[(r["texture"], r["train_solver"], (r["test_solver"], float(r["rtol"]), float(r["atol"])))].append(r)
    out = {}
    for key, rs in groups.items():
        bad = sum(bool(r["diverged"]) for r in rs)
        ok = [r for r in rs if not r["diverged"]]
        scores = [r["score"] for r in ok if r["score"] is not None]
        out[key] = ExactPoint(
            float(np.mean(scores)) if bad == 0 and scores else math.nan, bad > 0, len(rs), bad,
            [float(r["dt_median"]) for r in ok], min((float(r["dt_min"]) for r in ok), default=math.nan),
            max((float(r["dt_max"]) for r in ok), default=math.nan), [int(r["steps"]) for r in ok], [int(r["rejected_steps"]) for r in ok],
        )  # fmt: skip
    return out


def exact_keys(exact: dict) -> list[ExactKey]:
    return sorted({k[2] for k in exact}, key=lambda e: (SOLVER_ORDER.index(e[0]) if e[0] in SOLVER_ORDER else 99, e[0], -e[1], -e[2]))


def exact_label(key: ExactKey, keys: list[ExactKey]) -> str:
    """'exact dopri5', or with its tolerances where one solver ran at several."""
    solver, rtol, atol = key
    return f"exact {solver}" if sum(k[0] == solver for k in keys) == 1 else f"exact {solver} rtol={rtol:g} atol={atol:g}"


def _exact_at(exact: dict, tr: str, key: ExactKey) -> list[ExactPoint]:
    return [p for (t, tr_, k), p in sorted(exact.items(), key=lambda kv: kv[0][0]) if tr_ == tr and k == key]


def exact_columns(exact: dict | None, tr: str, cell) -> dict:
    """The extra "exact" columns of a Table II/III row of training solver tr: cell(points) each."""
    if not exact:
        return {}
    keys = exact_keys(exact)
    return {exact_label(k, keys): cell(_exact_at(exact, tr, k)) for k in keys}


def exact_flow_table(exact: dict) -> list[dict]:
    """Per training solver and adaptive test solver (and tolerance): the share of textures with no
    diverged run, the runs that did not diverge, the mean (and std) loss over converged textures,
    and the step size the controller settled on: the median over converged runs of each run's
    median accepted dt, and the smallest and largest accepted dt of those runs; the median accepted
    steps per run and the share of rejected steps."""
    rows = []
    train = _order(k[1] for k in exact)
    for tr in train:
        for key in exact_keys(exact):
            ps = _exact_at(exact, tr, key)
            if not ps:
                continue
            s = [p.score for p in ps if not math.isnan(p.score)]
            meds = [d for p in ps for d in p.dt_medians]
            steps = [n for p in ps for n in p.steps]
            rejected = [n for p in ps for n in p.rejected]
            tried = sum(steps) + sum(rejected)
            rows.append({
                "train": tr, "test": key[0], "rtol": key[1], "atol": key[2],
                "convergence": sum(not p.diverged for p in ps) / len(ps),
                "runs_ok": f"{sum(p.runs - p.diverged_runs for p in ps)}/{sum(p.runs for p in ps)}",
                "loss": float(np.mean(s)) if s else math.nan, "std": float(np.std(s)) if s else math.nan, "n": len(s),
                "dt median": float(np.median(meds)) if meds else math.nan,
                "dt min": min((p.dt_min for p in ps if p.dt_medians), default=math.nan),
                "dt max": max((p.dt_max for p in ps if p.dt_medians), default=math.nan),
                "steps median": float(np.median(steps)) if steps else math.nan,
                "rejected share": sum(rejected) / tried if tried else math.nan,
            })  # fmt: skip
    return rows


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


def all_textures(ax: Axes, exact: dict | None) -> list[str]:
    """Every texture with a fixed-step point (ax) or an adaptive one (exact, from aggregate_exact)."""
    return sorted(set(ax.textures) | {k[0] for k in exact or {}})


def points_at(points: dict, ax: Axes, tr: str, te: str, dt: float) -> list[Point]:
    """The textures' points at one (train solver, test solver, dt), where evaluated."""
    return [points[(t, tr, te, dt)] for t in ax.textures if (t, tr, te, dt) in points]


def converged_scores(points: dict, ax: Axes, tr: str, te: str, dt: float) -> list[float]:
    return [p.score for p in points_at(points, ax, tr, te, dt) if not math.isnan(p.score)]


def _pair_table(points: dict, ax: Axes, cells, extra=None) -> list[dict]:
    """One row per (train, test) pair; cells(points_at_dt) gives that row's columns for one dt;
    extra(train) the row's further columns (the exact flow's), if any."""
    rows = []
    for tr in ax.train:
        for te in ax.test:
            row = {"train": tr, "test": te}
            for dt in ax.dts:
                row.update({f"{name}dt={dt:g}": v for name, v in cells(points_at(points, ax, tr, te, dt)).items()})
            if extra is not None:
                row.update(extra(tr))
            rows.append(row)
    return rows


def _ratio(ps) -> float:
    return sum(not p.diverged for p in ps) / len(ps) if ps else math.nan


def _mean_loss(ps) -> float:
    s = [p.score for p in ps if not math.isnan(p.score)]
    return float(np.mean(s)) if s else math.nan


def convergence_table(points: dict, ax: Axes, exact: dict | None = None) -> list[dict]:
    """Table II: share of textures that do not diverge, per train-test pair and dt; with adaptive
    rows (exact, from aggregate_exact), the row's training solver's share under each of them."""

    def cells(ps: list[Point]) -> dict:
        return {
            "": sum(not p.diverged for p in ps) / len(ps) if ps else math.nan,
            "runs_ok ": f"{sum(p.runs - p.diverged_runs for p in ps)}/{sum(p.runs for p in ps)}",
        }

    return _pair_table(points, ax, cells, (lambda tr: exact_columns(exact, tr, _ratio)) if exact else None)


def loss_table(points: dict, ax: Axes, exact: dict | None = None) -> list[dict]:
    """Table III-style: mean (and std) over converged textures of the texture scores; with adaptive
    rows, the row's training solver's mean loss under each of them."""

    def cells(ps: list[Point]) -> dict:
        s = [p.score for p in ps if not math.isnan(p.score)]
        return {"": float(np.mean(s)) if s else math.nan, "std ": float(np.std(s)) if s else math.nan, "n ": len(s)}

    return _pair_table(points, ax, cells, (lambda tr: exact_columns(exact, tr, _mean_loss)) if exact else None)


def _texture_cell(p: Point | ExactPoint | None):
    """A model's mean loss at one point; a diverged point says how many of its runs diverged."""
    if p is None:
        return math.nan
    return f"diverged {p.diverged_runs}/{p.runs}" if p.diverged else p.score


def per_texture_table(points: dict, ax: Axes, exact: dict | None = None) -> list[dict]:
    """Table III texture by texture: one row per (texture, training solver), a column per test
    solver and dt (then per adaptive solver), each the mean loss over runs or "diverged k/n".
    The pooled tables above hide which texture a divergence or an ordering came from."""
    keys = exact_keys(exact) if exact else []
    rows = []
    for tex in all_textures(ax, exact):
        for tr in ax.train:
            row = {"texture": tex, "train": tr}
            row.update({f"{te} dt={dt:g}": _texture_cell(points.get((tex, tr, te, dt))) for te in ax.test for dt in ax.dts})
            row.update({exact_label(k, keys): _texture_cell(exact.get((tex, tr, k))) for k in keys})
            rows.append(row)
    return rows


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
    fixed training solver and dt) and VI (step sizes paired at a fixed train-test pair), each row
    with its raw p and its Holm-adjusted p_holm within its table."""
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
    # Each table is one family of tests: its raw p beside the Holm-adjusted one (multiple_testing.py).
    return {"table4_train_solvers": with_holm(iv), "table5_test_solvers": with_holm(v), "table6_step_sizes": with_holm(vi)}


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
