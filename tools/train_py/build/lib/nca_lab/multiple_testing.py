"""Holm's step-down adjustment of a family of p-values (docs/results/README.md, "Pre-registration":
each of Tables IV, V and VI is one family). statsmodels does the arithmetic; this module only
decides what a family is: the tests that produced a p-value. A comparison with no pairs, or with
every pair tied, is no test, keeps NaN and does not enlarge the family."""

from __future__ import annotations

import math

from statsmodels.stats.multitest import multipletests


def holm(pvalues: list[float]) -> list[float]:
    """Holm-adjusted p-values, in the order given; NaN stays NaN and is not counted."""
    tested = [i for i, p in enumerate(pvalues) if not math.isnan(p)]
    out = [math.nan] * len(pvalues)
    if tested:
        _, adjusted, _, _ = multipletests([pvalues[i] for i in tested], method="holm")
        for i, q in zip(tested, adjusted):
            out[i] = float(q)
    return out


def with_holm(rows: list[dict], column: str = "p") -> list[dict]:
    """The rows (one family of tests) with "p_holm" added beside their raw p."""
    adjusted = holm([float(r[column]) for r in rows])
    return [{**r, "p_holm": q} for r, q in zip(rows, adjusted)]
