"""Which integration of a learned field is "the exact flow": the reference-flow validation
(docs/results/README.md, "Which flow is the exact one").

Every zoo model is evaluated under each setting of a ladder of dopri5 tolerances (rtol 1e-3,
1e-4, 1e-5, atol scaled with it) and, beside it, bs3 at 1e-4 and RK4 at dt 0.1 and 0.05, all on
the same seeds. The reference is the loosest tolerance of the ladder whose loss agrees with the
next tighter one's for every model: the two model means (each the mean over its runs) differ by
no more than the spread of the model's runs at the tighter setting (their sample standard
deviation). A ladder in which no step agrees falls back on its tightest setting, and says so.

With the reference chosen, each model's discretisation gap is its loss at its training point
(its training solver at dt 1) minus its loss under the reference: positive when the training
discretisation scores better than the flow it integrates. The gaps are compared between
training solvers, paired over textures (Wilcoxon, Holm over the three pairs).
"""

from __future__ import annotations

import math
from collections import defaultdict
from itertools import combinations

import numpy as np

from .multiple_testing import with_holm
from .study_tables import wilcoxon_pair
from .trajectories import SEPARATED, Setting, separated_at


def model_losses(rows: list[dict], setting: Setting) -> dict[str, dict]:
    """model -> its runs under one setting: mean and sample sd of the loss (NaN with a diverged
    run), the median accepted and rejected steps per run, and its texture and training solver."""
    by_model: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        if setting.matches(r):
            by_model[r["model"]].append(r)
    out = {}
    for model, rs in by_model.items():
        scores = [r["score"] for r in rs if not r["diverged"] and r["score"] is not None]
        ok = len(scores) == len(rs)
        out[model] = {
            "texture": rs[0]["texture"], "train_solver": rs[0]["train_solver"], "runs": len(rs), "diverged_runs": len(rs) - len(scores),
            "loss": float(np.mean(scores)) if ok else math.nan, "sd": float(np.std(scores, ddof=1)) if ok and len(scores) > 1 else math.nan,
            "steps": float(np.median([r["steps"] for r in rs])), "rejected": float(np.median([r.get("rejected_steps") or 0 for r in rs])),
        }  # fmt: skip
    return out


def choose_reference(losses: dict[str, dict[str, dict]], ladder: list[str]) -> tuple[str, list[dict]]:
    """The loosest label of `ladder` (loosest first) whose every model's loss agrees with the next
    tighter label's within that one's run spread; (label, one row per step of the ladder)."""
    steps, chosen = [], None
    for loose, tight in zip(ladder, ladder[1:]):
        a, b = losses[loose], losses[tight]
        models = sorted(set(a) & set(b))
        ratios = [abs(a[m]["loss"] - b[m]["loss"]) / b[m]["sd"] if b[m]["sd"] > 0 else math.inf for m in models]
        ratios = [math.inf if math.isnan(x) else x for x in ratios]
        agree = sum(x <= 1 for x in ratios)
        worst = max(range(len(models)), key=lambda i: ratios[i]) if models else None
        steps.append({"setting": loose, "next tighter": tight, "models": len(models), "agree": agree,
                      "largest |diff| / sd": ratios[worst] if worst is not None else math.nan,
                      "worst model": models[worst] if worst is not None else ""})  # fmt: skip
        if chosen is None and models and agree == len(models):
            chosen = loose
    if chosen is None:
        chosen = ladder[-1]
        steps.append({"setting": chosen, "next tighter": "(none: no step of the ladder agreed; the tightest is used)", "models": 0, "agree": 0,
                      "largest |diff| / sd": math.nan, "worst model": ""})  # fmt: skip
    return chosen, steps


def validation_table(rows: list[dict], settings: list[Setting], trajectory_rows: list[dict] | None = None) -> list[dict]:
    """One row per model and setting: loss (mean, sd), steps accepted and rejected (median per run),
    and, from nca-trajectories, the state difference from the tightest setting at t = 10 and 50,
    its largest value over the sampled times and the time the runs separated, if they did."""
    traj: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in trajectory_rows or []:
        traj[(r["model"], r["setting"])].append(r)
    out = []
    for s in settings:
        for model, v in sorted(model_losses(rows, s).items()):
            row = {"model": model, "texture": v["texture"], "train": v["train_solver"], "setting": s.label, "loss": v["loss"], "sd": v["sd"],
                   "diverged runs": v["diverged_runs"], "steps": v["steps"], "rejected": v["rejected"]}  # fmt: skip
            tr = sorted(traj.get((model, s.label), []), key=lambda r: r["t"])
            if trajectory_rows is not None:  # every row the same columns (the CSV's header is the first row's)
                at = {r["t"]: r["rms_diff"] for r in tr}
                separated = separated_at(tr) if tr else None
                row.update({"rms diff t=10": at.get(10.0, math.nan), "rms diff t=50": at.get(50.0, math.nan),
                            "rms diff max": max((r["rms_diff"] for r in tr), default=math.nan), "state rms": tr[-1]["ref_rms"] if tr else math.nan,
                            f"separated (>{SEPARATED:g} state rms) at": separated if separated is not None else (f"not by t={tr[-1]['t']:g}" if tr else "-")})  # fmt: skip
            out.append(row)
    return out


def discretisation_gaps(train_rows: list[dict], reference_rows: list[dict], reference: Setting, train_dt: float = 1.0) -> list[dict]:
    """Per model: its loss at its training point (its training solver at train_dt, from the
    fixed-step rows) and under the reference, and the gap between them."""
    ref = model_losses(reference_rows, reference)
    out = []
    for model, v in sorted(ref.items()):
        own = model_losses([r for r in train_rows if r["model"] == model], Setting(v["train_solver"], dt=train_dt)).get(model)
        if own is None:
            continue
        out.append({"model": model, "texture": v["texture"], "train": v["train_solver"], "training point": own["loss"],
                    "reference": v["loss"], "gap": own["loss"] - v["loss"], "relative gap": (own["loss"] - v["loss"]) / v["loss"]})  # fmt: skip
    return out


def gap_tests(gaps: list[dict]) -> list[dict]:
    """Wilcoxon of the relative gap between each pair of training solvers, paired over textures, Holm over the pairs."""
    by = {(g["texture"], g["train"]): g["relative gap"] for g in gaps}
    textures = sorted({g["texture"] for g in gaps})
    solvers = [s for s in ("euler", "heun", "rk4") if any(g["train"] == s for g in gaps)]
    rows = []
    for a, b in combinations(solvers, 2):
        xa = [by.get((t, a), math.nan) for t in textures]
        xb = [by.get((t, b), math.nan) for t in textures]
        rows.append({"A (train)": a, "B (train)": b, "median gap A": float(np.nanmedian(xa)), "median gap B": float(np.nanmedian(xb)), **wilcoxon_pair(xa, xb)})
    return with_holm(rows)


def reference_tables(rows: list[dict], trajectory_rows: list[dict] | None, settings: list[Setting], ladder: list[Setting]) -> dict[str, list[dict]]:
    """The validation's tables from every evaluated row (fixed-step and adaptive, the settings'
    among them): the ladder's agreement steps, the per-model validation table, each model's
    discretisation gap against the chosen reference and the gap tests between training solvers."""
    losses = {s.label: model_losses(rows, s) for s in ladder}
    present = [s for s in ladder if losses[s.label]]
    if len(present) < 2:
        return {}
    chosen, steps = choose_reference(losses, [s.label for s in present])
    reference = next(s for s in present if s.label == chosen)
    gaps = discretisation_gaps(rows, rows, reference)
    return {
        "reference_ladder": [{**s, "chosen": s["setting"] == chosen} for s in steps],
        "reference_validation": validation_table(rows, [s for s in settings if any(s.matches(r) for r in rows)], trajectory_rows),
        "discretisation_gap": gaps,
        "discretisation_gap_tests": gap_tests(gaps),
    }
