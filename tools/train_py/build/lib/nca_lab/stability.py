"""The linear stability picture's arithmetic (docs/method.md section 3): each Runge-Kutta
method's stability function R(z), the largest step at which none of a set of decaying modes
grows, where a region ends on the real axis, and the eigenvalue lists as stiffness rows write
them (stiffness.py measures the eigenvalues; stiffness_points.py sets them against the study's
points; both build on this module, which builds on neither).
"""

from __future__ import annotations

import math

import numpy as np

from .tableaux import Tableau, get_tableau

DT_SCAN_STEP = 1e-3  # resolution of dt_stable
DT_SCAN_MAX = 10.0  # the scan's end: a dt_stable at this bound means "no limit found below it"


def stability_polynomial(tableau: Tableau) -> np.ndarray:
    """Coefficients of R(z), lowest power first: 1, then b . A^(k-1) . 1 for k = 1..stages."""
    a, b = np.array(tableau.a), np.array(tableau.b)
    coeffs, v = [1.0], np.ones(len(b))
    for _ in range(tableau.stages):
        coeffs.append(float(b @ v))
        v = a @ v
    return np.array(coeffs)


def amplification(tableau: Tableau, z: np.ndarray) -> np.ndarray:
    """|R(z)|: how much one step multiplies a mode with dt * eigenvalue = z."""
    return np.abs(np.polynomial.polynomial.polyval(z, stability_polynomial(tableau)))


def stable_dt(tableau: Tableau, lams: np.ndarray) -> float:
    """Largest dt (to DT_SCAN_STEP) up to which no decaying mode of `lams` grows under one step:
    |R(dt lam)| <= 1 for every lam with Re lam < 0, at every dt of the scan up to it."""
    decaying = lams[lams.real < 0]
    if decaying.size == 0:
        return math.inf
    dts = np.arange(1, round(DT_SCAN_MAX / DT_SCAN_STEP) + 1) * DT_SCAN_STEP
    grows = (amplification(tableau, dts[:, None] * decaying[None, :]) > 1 + 1e-12).any(axis=1)
    first = int(np.argmax(grows)) if grows.any() else len(dts)
    return float(dts[first - 1]) if first > 0 else 0.0


def real_axis_limit(solver: str) -> float:
    """Where the solver's stability region ends on the negative real axis (-2 for Euler and Heun,
    about -2.785 for RK4): the largest |z| with |R(-|z|)| <= 1 all the way from 0."""
    z = -np.linspace(0, 4, 40001)
    bad = np.nonzero(amplification(get_tableau(solver), z) > 1 + 1e-12)[0]
    return float(z[bad[0] - 1]) if bad.size else float(z[-1])


def format_eigenvalues(lams: np.ndarray) -> str:
    """One eigenvalue per conjugate pair (Im >= 0), largest magnitude first."""
    upper = sorted({(round(z.real, 4), round(abs(z.imag), 4)) for z in lams}, key=lambda z: -abs(complex(*z)))
    return " ".join(f"{re:.4g}{im:+.4g}j" for re, im in upper)


def parse_eigenvalues(text: str) -> np.ndarray:
    """The eigenvalues of a row's `eigenvalues_*` text, conjugates restored."""
    upper = np.array([complex(t) for t in text.split()])
    return np.concatenate([upper, upper[upper.imag != 0].conj()])


def row_eigenvalues(row: dict) -> np.ndarray:
    """Both searches' eigenvalues of a row (from run_stiffness or stiffness.csv), read from its text columns."""
    return np.concatenate([parse_eigenvalues(row["eigenvalues_lm"]), parse_eigenvalues(row["eigenvalues_li"])])
