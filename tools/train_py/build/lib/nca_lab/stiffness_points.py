"""The stiffness rows set against the study's fixed-step points: does a solver fail only where the
linear picture says it amplifies a mode?

Why: nca-stiffness gives, per model, the eigenvalues of its Jacobian at the grown texture; nca-eval
gives, per (model, test solver, dt), how many runs diverged and the loss of the others. This joins
them: for each fixed-step point, the largest |R(dt lam)| of the test solver over the decaying modes
found (the same modes dt_stable is taken over, stiffness.py), next to its outcome. A point at
largest |R| <= 1 is one where the solver's step damps every mode found; the summary counts how
those points and the others fared.

The eigenvalues are read back from the rows' text columns (4 significant digits,
stability.format_eigenvalues), so a point within about 1e-3 of |R| = 1 may fall either side.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from .atomic_file import write_atomic, write_csv
from .stability import amplification, row_eigenvalues
from .tableaux import get_tableau

COLUMNS = ["model", "train_solver", "test_solver", "dt", "largest_R", "runs", "diverged_runs", "loss"]


def largest_amplification(row: dict, solver: str, dt: float) -> float:
    """max |R(dt lam)| of `solver` over the decaying modes of a stiffness row (0 if none decays)."""
    lams = row_eigenvalues(row)
    decaying = lams[lams.real < 0]
    if decaying.size == 0:
        return 0.0
    return float(amplification(get_tableau(solver), dt * decaying).max())


def point_rows(stiffness_rows: list[dict], eval_rows: list[dict]) -> list[dict]:
    """One row per fixed-step point of a model that has a stiffness row; adaptive points (dt None)
    and models without one are left out."""
    by_model = {r["model"]: r for r in stiffness_rows}
    runs: dict[tuple, list[dict]] = defaultdict(list)
    for r in eval_rows:
        if r["model"] in by_model and r["dt"] is not None:
            runs[(r["model"], r["test_solver"], float(r["dt"]))].append(r)
    points = []
    for (model, solver, dt), rs in sorted(runs.items(), key=lambda kv: (kv[0][0], kv[0][1], -kv[0][2])):
        alive = [float(r["score"]) for r in rs if not r["diverged"]]
        points.append({
            "model": model,
            "train_solver": by_model[model]["train_solver"],
            "test_solver": solver,
            "dt": dt,
            "largest_R": largest_amplification(by_model[model], solver, dt),
            "runs": len(rs),
            "diverged_runs": len(rs) - len(alive),
            "loss": float(np.mean(alive)) if alive else None,
        })
    return points


def summary(points: list[dict]) -> dict:
    """How the points at largest |R| <= 1 and those above fared (a point diverged if any run did)."""
    damped = [p for p in points if p["largest_R"] <= 1.0]
    amplified = [p for p in points if p["largest_R"] > 1.0]
    failed = [p for p in points if p["diverged_runs"]]
    return {
        "points": len(points),
        "damped": len(damped),
        "damped_diverged": sum(1 for p in damped if p["diverged_runs"]),
        "amplified": len(amplified),
        "amplified_diverged": sum(1 for p in amplified if p["diverged_runs"]),
        "diverged_R_range": (min(p["largest_R"] for p in failed), max(p["largest_R"] for p in failed)) if failed else None,
    }


ORDER = {"euler": 0, "heun": 1, "rk4": 2}


def _confusion_row(points: list[dict], **labels) -> dict:
    def count(amplified: bool, diverged: bool) -> int:
        return sum((p["largest_R"] > 1.0) == amplified and bool(p["diverged_runs"]) == diverged for p in points)

    return {**labels, "amplified, diverged": count(True, True), "amplified, lived": count(True, False),
            "not amplified, diverged": count(False, True), "not amplified, lived": count(False, False)}  # fmt: skip


def confusion(points: list[dict]) -> list[dict]:
    """Amplified (largest |R| > 1) or not against diverged (any run) or not, per test solver and
    dt; then the same over the points where a model trained with a higher-order solver is tested
    under a cruder one (a lower order than its training solver's) at dt >= 0.5, where Table II's
    signature lives."""
    keys = sorted({(p["test_solver"], p["dt"]) for p in points}, key=lambda k: (ORDER.get(k[0], 9), -k[1]))
    rows = [_confusion_row([p for p in points if (p["test_solver"], p["dt"]) == k], test=k[0], dt=k[1]) for k in keys]
    cruder = [p for p in points if ORDER.get(p["test_solver"], 9) < ORDER.get(p["train_solver"], -1) and p["dt"] >= 0.5]
    rows.append(_confusion_row(cruder, test="cruder than the training solver", dt="1 and 0.5"))
    rows.append(_confusion_row(points, test="all", dt="all"))
    return rows


def markdown(points: list[dict]) -> str:
    s = summary(points)
    lines = [
        "# The stiffness against the fixed-step points (nca-stiffness --against)",
        "",
        "`largest |R|`: the largest amplification of one step of the test solver at that dt over the decaying "
        "modes found at the model's grown texture (stiffness.md); above 1, the step amplifies a mode the flow "
        "damps. A point diverged when any of its runs did; `loss`: the mean over the runs that did not. "
        "tools/train_py/nca_lab/stiffness_points.py explains the join.",
        "",
        f"{s['points']} points. At largest |R| <= 1: {s['damped']}, of which {s['damped_diverged']} diverged. "
        f"Above 1: {s['amplified']}, of which {s['amplified_diverged']} diverged.",
    ]
    if s["diverged_R_range"]:
        lo, hi = s["diverged_R_range"]
        lines[-1] += f" The diverged points' largest |R|: {lo:.3f} to {hi:.3f}."
    lines += ["", "Amplified (largest |R| > 1) or not, against diverged (any run) or not:", "",
              "| test solver | dt | amplified, diverged | amplified, lived | not amplified, diverged | not amplified, lived |", "|---|---|---:|---:|---:|---:|"]
    lines += [f"| {c['test']} | {c['dt']} | {c['amplified, diverged']} | {c['amplified, lived']} | {c['not amplified, diverged']} | {c['not amplified, lived']} |" for c in confusion(points)]
    lines += [
        "",
        "| model | training solver | test solver | dt | largest abs(R) | diverged runs | loss |",
        "|---|---|---|---:|---:|---:|---:|",
    ]
    for p in points:
        loss = "-" if p["loss"] is None else f"{p['loss']:.3f}"
        lines.append(f"| {p['model']} | {p['train_solver']} | {p['test_solver']} | {p['dt']:g} | {p['largest_R']:.3f} | {p['diverged_runs']}/{p['runs']} | {loss} |")
    return "\n".join(lines) + "\n"


def write_points(stiffness_rows: list[dict], eval_rows: list[dict], out: Path) -> list[dict]:
    """stiffness_points.csv and stiffness_points.md in `out`, from nca-eval's result rows
    (eval_results.read_results)."""
    points = point_rows(stiffness_rows, eval_rows)
    if not points:
        raise ValueError("the evaluation results hold no fixed-step point of any of these models; were they evaluated under the same names?")
    write_csv(out / "stiffness_points.csv", [{k: p[k] for k in COLUMNS} for p in points], COLUMNS)
    write_atomic(out / "stiffness_points.md", markdown(points))
    return points
