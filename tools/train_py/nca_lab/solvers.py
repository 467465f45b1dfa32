"""Explicit Runge-Kutta methods as Butcher tableaux, and the one executor for all of them.

Every solver of the study is data, not code: Euler, Heun and RK4 differ only in their
(a, b, c). dt multiplies every stage increment, so the methods are right at any step
size (the official Noise-NCA RK4 dropped dt inside its stages, right only at dt = 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction as F
from typing import Callable, TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class Tableau:
    name: str
    a: tuple[tuple[float, ...], ...]  # strictly lower triangular, s x s
    b: tuple[float, ...]  # weights of the final combination
    c: tuple[float, ...]  # stage times (row sums of a)
    order: int  # classical order of accuracy

    @property
    def stages(self) -> int:
        return len(self.b)

    def to_json(self) -> dict:
        return {"a": [list(r) for r in self.a], "b": list(self.b), "c": list(self.c), "order": self.order}


def _tableau(name: str, a: list[list[F]], b: list[F], order: int) -> Tableau:
    s = len(b)
    full = [[float(a[i][j]) if i < len(a) and j < len(a[i]) else 0.0 for j in range(s)] for i in range(s)]
    c = tuple(float(sum(a[i], F(0))) if i < len(a) else 0.0 for i in range(s))
    return Tableau(name, tuple(tuple(r) for r in full), tuple(float(x) for x in b), c, order)


TABLEAUX: dict[str, Tableau] = {
    t.name: t
    for t in [
        _tableau("euler", [[]], [F(1)], 1),
        _tableau("heun", [[], [F(1)]], [F(1, 2), F(1, 2)], 2),  # improved Euler (ImE)
        _tableau("midpoint", [[], [F(1, 2)]], [F(0), F(1)], 2),
        _tableau("ralston", [[], [F(2, 3)]], [F(1, 4), F(3, 4)], 2),
        _tableau("ssprk3", [[], [F(1)], [F(1, 4), F(1, 4)]], [F(1, 6), F(1, 6), F(2, 3)], 3),
        _tableau("rk4", [[], [F(1, 2)], [F(0), F(1, 2)], [F(0), F(0), F(1)]], [F(1, 6), F(1, 3), F(1, 3), F(1, 6)], 4),
    ]
}


def get_tableau(name: str) -> Tableau:
    try:
        return TABLEAUX[name]
    except KeyError:
        raise ValueError(f"unknown solver {name!r}; choose one of {', '.join(TABLEAUX)}") from None


def rk_step(field: Callable[[float, T], T], y: T, t: float, dt: float, tableau: Tableau) -> T:
    """One step y(t) -> y(t + dt): stage inputs y + dt * sum_j a_ij k_j, then y + dt * sum_i b_i k_i.

    ``field(t, y)`` gives dy/dt; ``y`` is anything with + and scalar * (a float, a tensor).
    Zero coefficients are skipped so Euler costs one evaluation and no extra tensors.
    """
    ks: list[T] = []
    for i in range(tableau.stages):
        yi = y
        for j, aij in enumerate(tableau.a[i][:i]):
            if aij != 0.0:
                yi = yi + (dt * aij) * ks[j]
        ks.append(field(t + tableau.c[i] * dt, yi))
    out = y
    for bi, k in zip(tableau.b, ks):
        if bi != 0.0:
            out = out + (dt * bi) * k
    return out
