"""The study's Runge-Kutta methods as data: Butcher tableaux and embedded pairs.

Every solver of the study is data, not code: Euler, Heun and RK4 differ only in their
(a, b, c), and one executor (solvers.py) runs them all. dt multiplies every stage increment,
so the methods are right at any step size (the official Noise-NCA RK4 dropped dt inside its
stages, right only at dt = 1).

Embedded pairs (EMBEDDED_PAIRS: Bogacki-Shampine 3(2) `bs3`, Dormand-Prince 5(4) `dopri5`) are
data too: a tableau (a, b, c) plus a second row of weights b_hat of lower order, whose
difference from b estimates the local error. Both pairs are FSAL (first same as last): their
last stage is f(y_new), the next step's first stage, so an accepted step costs one field
evaluation less than its stage count.
The pairs live apart from TABLEAUX, the fixed-step solvers that training uses and that
tests/fixtures/tableaux.json and src/solvers/tableaux.ts mirror; they are written to
tests/fixtures/adaptive.json instead (docs/method.md, "Adaptive test solvers").
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction as F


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


def _full(a: list[list[F]], s: int) -> list[list[F]]:
    return [[a[i][j] if i < len(a) and j < len(a[i]) else F(0) for j in range(s)] for i in range(s)]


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


@dataclass(frozen=True)
class EmbeddedPair:
    """An embedded Runge-Kutta pair: one set of stages, two solutions of different order."""

    name: str
    a: tuple[tuple[float, ...], ...]  # strictly lower triangular, s x s
    b: tuple[float, ...]  # weights of the propagated (higher-order) solution
    b_hat: tuple[float, ...]  # weights of the embedded (lower-order) solution
    c: tuple[float, ...]  # stage times (row sums of a)
    order: int  # order of b
    embedded_order: int  # order of b_hat
    fsal: bool  # first same as last: a's last row is b, so the last stage is f(y_new)
    e: tuple[float, ...]  # error weights b - b_hat, exact (from the rationals, not the floats)

    @property
    def stages(self) -> int:
        return len(self.b)

    @property
    def tableau(self) -> Tableau:
        """The propagated solution as a fixed-step method (for order tests)."""
        return Tableau(self.name, self.a, self.b, self.c, self.order)

    @property
    def embedded(self) -> Tableau:
        """The embedded solution as a fixed-step method (for order tests)."""
        return Tableau(f"{self.name}-embedded", self.a, self.b_hat, self.c, self.embedded_order)

    def to_json(self) -> dict:
        return {
            "a": [list(r) for r in self.a], "b": list(self.b), "b_hat": list(self.b_hat), "c": list(self.c), "e": list(self.e),
            "order": self.order, "embedded_order": self.embedded_order, "fsal": self.fsal,
        }  # fmt: skip


def _pair(name: str, a: list[list[F]], b: list[F], b_hat: list[F], order: int, embedded_order: int) -> EmbeddedPair:
    s = len(b)
    full = _full(a, s)
    c = [sum(row, F(0)) for row in full]
    fsal = full[-1] == b and b[-1] == 0 and c[-1] == 1
    as_float = lambda xs: tuple(float(x) for x in xs)  # noqa: E731
    return EmbeddedPair(
        name, tuple(as_float(r) for r in full), as_float(b), as_float(b_hat), as_float(c), order, embedded_order, fsal,
        as_float(x - y for x, y in zip(b, b_hat)),
    )  # fmt: skip


EMBEDDED_PAIRS: dict[str, EmbeddedPair] = {
    p.name: p
    for p in [
        # Bogacki & Shampine (1989): 3rd order, embedded 2nd order, FSAL (4 stages, 3 evaluations a step).
        _pair("bs3", [[], [F(1, 2)], [F(0), F(3, 4)], [F(2, 9), F(1, 3), F(4, 9)]],
              [F(2, 9), F(1, 3), F(4, 9), F(0)], [F(7, 24), F(1, 4), F(1, 3), F(1, 8)], 3, 2),
        # Dormand & Prince (1980), RK5(4)7M: 5th order, embedded 4th order, FSAL (7 stages, 6 evaluations a step).
        _pair(
            "dopri5",
            [
                [],
                [F(1, 5)],
                [F(3, 40), F(9, 40)],
                [F(44, 45), F(-56, 15), F(32, 9)],
                [F(19372, 6561), F(-25360, 2187), F(64448, 6561), F(-212, 729)],
                [F(9017, 3168), F(-355, 33), F(46732, 5247), F(49, 176), F(-5103, 18656)],
                [F(35, 384), F(0), F(500, 1113), F(125, 192), F(-2187, 6784), F(11, 84)],
            ],
            [F(35, 384), F(0), F(500, 1113), F(125, 192), F(-2187, 6784), F(11, 84), F(0)],
            [F(5179, 57600), F(0), F(7571, 16695), F(393, 640), F(-92097, 339200), F(187, 2100), F(1, 40)],
            5, 4,
        ),
    ]
}  # fmt: skip


def get_tableau(name: str) -> Tableau:
    """A fixed-step solver (what training and fixed-dt tests use)."""
    try:
        return TABLEAUX[name]
    except KeyError:
        if name in EMBEDDED_PAIRS:
            raise ValueError(f"solver {name!r} is adaptive (a test solver of nca-eval and nca-study); choose a fixed-step one: {', '.join(TABLEAUX)}") from None
        raise ValueError(f"unknown solver {name!r}; choose one of {', '.join(TABLEAUX)}") from None


def is_adaptive(name: str) -> bool:
    return name in EMBEDDED_PAIRS


def get_pair(name: str) -> EmbeddedPair:
    try:
        return EMBEDDED_PAIRS[name]
    except KeyError:
        raise ValueError(f"unknown adaptive solver {name!r}; choose one of {', '.join(EMBEDDED_PAIRS)}") from None


def check_test_solver(name: str) -> None:
    """A test solver is a fixed-step tableau or an embedded pair."""
    if name not in TABLEAUX and name not in EMBEDDED_PAIRS:
        raise ValueError(f"unknown solver {name!r}; choose one of {', '.join([*TABLEAUX, *EMBEDDED_PAIRS])}")
