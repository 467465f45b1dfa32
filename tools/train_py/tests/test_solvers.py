import math

import numpy as np
import pytest
import torch

from nca_lab.solvers import rk_step
from nca_lab.tableaux import TABLEAUX, get_tableau
from conftest import active_model


@pytest.mark.parametrize("name", list(TABLEAUX))
def test_tableau_is_consistent(name):
    t = TABLEAUX[name]
    assert math.isclose(sum(t.b), 1.0)
    for i in range(t.stages):
        assert all(v == 0.0 for v in t.a[i][i:]), "explicit methods are strictly lower triangular"
        assert math.isclose(sum(t.a[i]), t.c[i], abs_tol=1e-15)


def _observed_order(name: str, field, y0: float, t_end: float, exact: float) -> float:
    errors, steps = [], [32, 64, 128, 256]  # fine enough to be in the asymptotic range
    for n in steps:
        y, dt = y0, t_end / n
        for k in range(n):
            y = rk_step(field, y, k * dt, dt, TABLEAUX[name])
        errors.append(abs(y - exact))
    return -np.polyfit(np.log(steps), np.log(errors), 1)[0]


@pytest.mark.parametrize("name", list(TABLEAUX))
def test_order_of_convergence_on_linear_ode(name):
    # y' = -2 y: error ~ dt^p, so the log-log slope of error vs step count is -p.
    slope = _observed_order(name, lambda t, y: -2.0 * y, 1.0, 1.0, math.exp(-2.0))
    assert abs(slope - TABLEAUX[name].order) < 0.1, f"{name}: slope {slope:.3f}"


@pytest.mark.parametrize("name", list(TABLEAUX))
def test_order_of_convergence_on_nonlinear_nonautonomous_ode(name):
    # y' = y cos t, y(0) = 1 -> y = exp(sin t): exercises c and the nonlinear order conditions.
    slope = _observed_order(name, lambda t, y: y * math.cos(t), 1.0, 2.0, math.exp(math.sin(2.0)))
    assert abs(slope - TABLEAUX[name].order) < 0.1, f"{name}: slope {slope:.3f}"


def test_unknown_solver_names_the_choices():
    with pytest.raises(ValueError, match="unknown solver 'rk5'.*euler"):
        get_tableau("rk5")


@pytest.mark.parametrize("dt", [1.0, 0.5, 0.1])
def test_nca_step_matches_hand_written_formulas(dt):
    m = active_model()
    s = m.seed(3, 2, 16, 16)
    f = m.field_reference
    with torch.no_grad():
        euler = s + dt * f(s)
        k1 = f(s)
        k2 = f(s + dt * k1)
        heun = s + dt / 2 * (k1 + k2)
        r1 = f(s)
        r2 = f(s + dt / 2 * r1)
        r3 = f(s + dt / 2 * r2)
        r4 = f(s + dt * r3)
        rk4 = s + dt / 6 * (r1 + 2 * r2 + 2 * r3 + r4)
        for name, expected in [("euler", euler), ("heun", heun), ("rk4", rk4)]:
            got = m.step(s, TABLEAUX[name], dt)
            assert torch.allclose(got, expected, atol=2e-6), name
        # the methods really differ, so the comparison above can fail
        assert (heun - euler).abs().max() > 1e-3 * dt
