"""How much of a loss is the training run's luck: the seed replicates' variance components
(docs/results/README.md, "Seed noise against solver effects").

Data: the textures trained with several seeds (each (texture, training solver) cell holds one
model per seed), every model evaluated with the same test runs. Two views, per test point
(test solver, dt):

- The seed spread: per cell, the standard deviation over its seeds of the models' losses (each
  the mean over its runs), beside the difference between training solvers on one seed each and
  on the seeds' means. A difference between two single-seed cells has a seed noise of
  sqrt(2) x the seed sd, the yardstick the tables' per-texture differences must clear.
- A variance decomposition by a linear mixed model (statsmodels MixedLM, REML):
  log(loss) ~ training solver (fixed) + texture (random intercept) + model within texture and
  solver (a variance component: the training seed) + residual (the test run). Why a mixed model
  rather than a nested ANOVA: a point where some models diverged loses them, so the design is not
  balanced, and REML handles that; on balanced data it gives the ANOVA estimates. Why the log:
  the textures' losses differ by a factor of 2.5 and their run spreads with them, and the
  primary comparison is relative, so the components are read as relative spreads (sqrt(var) of
  0.05 is about 5%). With three textures the texture component rests on two degrees of freedom:
  it is reported, not interpreted.
"""

from __future__ import annotations

import math
import warnings
from collections import defaultdict
from itertools import combinations

import numpy as np
import pandas as pd
import statsmodels.formula.api as smf
from statsmodels.tools.sm_exceptions import ConvergenceWarning

from .study_primary import runs_by_model


def _model_means(rows: list[dict]) -> dict[tuple, dict[str, float]]:
    """(texture, train, test, dt) -> {model: mean loss over its runs}, models with no diverged run."""
    out: dict[tuple, dict[str, float]] = defaultdict(dict)
    for (*cell, model), rs in runs_by_model(rows).items():
        if not any(r["diverged"] for r in rs):
            out[tuple(cell)][model] = float(np.mean([r["score"] for r in rs]))
    return out


def replicated_textures(rows: list[dict]) -> list[str]:
    """Textures with a cell holding more than one model (training seed)."""
    models: dict[tuple, set] = defaultdict(set)
    for r in rows:
        models[(r["texture"], r["train_solver"])].add(r["model"])
    return sorted({t for (t, _), ms in models.items() if len(ms) > 1})


def seed_spread(rows: list[dict]) -> list[dict]:
    """Per (training solver, test solver, dt): the median over textures of the seed sd, and of
    the run sd (within a model), the seeds behind it."""
    means = _model_means(rows)
    run_sd: dict[tuple, list[float]] = defaultdict(list)
    for (t, tr, te, dt, _), rs in runs_by_model(rows).items():
        scores = [r["score"] for r in rs if not r["diverged"]]
        if len(scores) > 1:
            run_sd[(tr, te, dt)].append(float(np.std(scores, ddof=1)))
    seed_sd: dict[tuple, list[float]] = defaultdict(list)
    rel_sd: dict[tuple, list[float]] = defaultdict(list)
    for (t, tr, te, dt), ms in means.items():
        if len(ms) > 1:
            v = list(ms.values())
            seed_sd[(tr, te, dt)].append(float(np.std(v, ddof=1)))
            rel_sd[(tr, te, dt)].append(float(np.std(v, ddof=1) / np.mean(v)))
    return [
        {"train": tr, "test": te, "dt": dt, "textures": len(sds), "seed sd (median)": float(np.median(sds)), "seed sd / loss (median)": float(np.median(rel_sd[(tr, te, dt)])),
         "seed sd (max)": float(np.max(sds)), "run sd (median)": float(np.median(run_sd[(tr, te, dt)])) if run_sd[(tr, te, dt)] else math.nan}
        for (tr, te, dt), sds in sorted(seed_sd.items(), key=lambda kv: (kv[0][0], kv[0][1], -kv[0][2]))
    ]  # fmt: skip


def solver_differences(rows: list[dict]) -> list[dict]:
    """Per (test solver, dt, training solver pair): per texture the difference of the seeds' mean
    losses (B - A) and its seed noise; the median over textures of |B - A| / (sqrt(2) x seed sd of
    one cell): above 1, the solver difference exceeds what two single-seed cells differ by chance."""
    means = _model_means(rows)
    out = []
    points = sorted({(k[2], k[3]) for k in means}, key=lambda p: (p[0], -p[1]))
    solvers = sorted({k[1] for k in means}, key=lambda s: ["euler", "heun", "rk4"].index(s) if s in ("euler", "heun", "rk4") else 9)
    for te, dt in points:
        for a, b in combinations(solvers, 2):
            diffs, ratios, signs = [], [], []
            for t in sorted({k[0] for k in means}):
                ma, mb = means.get((t, a, te, dt), {}), means.get((t, b, te, dt), {})
                if len(ma) < 2 or len(mb) < 2:
                    continue
                d = float(np.mean(list(mb.values())) - np.mean(list(ma.values())))
                noise = math.sqrt(2) * math.sqrt((np.var(list(ma.values()), ddof=1) + np.var(list(mb.values()), ddof=1)) / 2)
                diffs.append(d)
                ratios.append(abs(d) / noise if noise > 0 else math.inf)
                signs.append(int(math.copysign(1, d)) if d else 0)
            if diffs:
                out.append({"test": te, "dt": dt, "A (train)": a, "B (train)": b, "textures": len(diffs), "median B - A": float(np.median(diffs)),
                            "B lower on": sum(s < 0 for s in signs), "median |B - A| / single-seed noise": float(np.median(ratios)),
                            "textures where |B - A| > single-seed noise": sum(r > 1 for r in ratios)})  # fmt: skip
    return out


def decompose(rows: list[dict], test: str, dt: float) -> dict:
    """The mixed model at one test point: variances of texture, seed and run (log loss), the
    fixed effects of each training solver against the first, with standard errors."""
    frame = pd.DataFrame(
        [{"texture": r["texture"], "train": r["train_solver"], "model": r["model"], "log_loss": math.log(r["score"])}
         for r in rows if r["test_solver"] == test and r.get("dt") is not None and math.isclose(float(r["dt"]), dt) and not r["diverged"]]
    )  # fmt: skip
    res = {"test": test, "dt": dt, "observations": len(frame), "models": frame["model"].nunique() if len(frame) else 0}
    if len(frame) == 0 or frame["texture"].nunique() < 2:
        return {**res, "converged": False, "note": "fewer than two textures"}
    order = [s for s in ("euler", "heun", "rk4") if s in set(frame["train"])]
    frame["train"] = pd.Categorical(frame["train"], categories=order)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConvergenceWarning)
        fit = smf.mixedlm("log_loss ~ C(train)", frame, groups="texture", re_formula="1", vc_formula={"model": "0 + C(model)"}).fit(reml=True)
    res.update({
        "converged": bool(fit.converged),
        # statsmodels' warnings (e.g. "on the boundary of the parameter space", a component near 0) said beside the numbers.
        "note": "; ".join(sorted({str(w.message) for w in caught if issubclass(w.category, ConvergenceWarning)})),
        "var texture": float(fit.cov_re.iloc[0, 0]), "var seed": float(fit.vcomp[0]), "var run": float(fit.scale),
    })  # fmt: skip
    for s in order[1:]:
        name = f"C(train)[T.{s}]"
        res[f"{s} - {order[0]} (log)"] = float(fit.fe_params[name])
        res[f"{s} - {order[0]} se"] = float(fit.bse_fe[name])
    total = res["var texture"] + res["var seed"] + res["var run"]
    res.update({"share texture": res["var texture"] / total, "share seed": res["var seed"] / total, "share run": res["var run"] / total})
    return res


def decomposition_table(rows: list[dict]) -> list[dict]:
    points = sorted({(r["test_solver"], float(r["dt"])) for r in rows if r.get("dt") is not None}, key=lambda p: (p[0], -p[1]))
    return [decompose(rows, te, dt) for te, dt in points]


def variance_tables(rows: list[dict], replicate_rows: list[dict]) -> dict[str, list[dict]]:
    """The three views for the textures that have replicates: their first training runs (rows)
    and the replicates together."""
    data = replicate_rows + [r for r in rows if r["texture"] in {x["texture"] for x in replicate_rows}]
    return {"seed_spread": seed_spread(data), "solver_vs_seed": solver_differences(data), "variance_components": decomposition_table(data)}
