"""The one Runge-Kutta executor: any tableau or embedded pair of tableaux.py, one step at a
time, and the adaptive integration of embedded pairs (error norm, step-size controller,
AdaptiveIntegrator).

The same stage loop runs the fixed-step methods and the embedded pairs; for a pair the
difference of its two combinations, dt * sum_i (b_i - b_hat_i) k_i, estimates the local error,
and a standard controller (Controller, AdaptiveIntegrator) chooses the step size from it. The
higher-order solution is the one carried on (local extrapolation, as in Dormand & Prince 1980,
Hairer's DOPRI5 and scipy's RK45/RK23).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence, TypeVar

import torch

from .tableaux import EmbeddedPair, Tableau

T = TypeVar("T")


def _stages(field: Callable[[float, T], T], y: T, t, dt, a: Sequence[Sequence[float]], c: Sequence[float], k1: T | None = None) -> tuple[list[T], T]:
    """The stage derivatives k_i = f(t + c_i dt, y + dt sum_j a_ij k_j), and the last stage's input.

    A given k1 (= f(t, y), known from the previous step) is used instead of evaluating it.
    dt may be a number or a tensor broadcastable to y (one step size per group of rows)."""
    ks: list[T] = []
    yi = y
    for i in range(len(c)):
        yi = y
        for j, aij in enumerate(a[i][:i]):
            if aij != 0.0:
                yi = yi + (dt * aij) * ks[j]
        ks.append(k1 if i == 0 and k1 is not None else field(t + c[i] * dt, yi))
    return ks, yi


def _combine(y: T, dt, weights: Sequence[float], ks: list[T]) -> T:
    out = y
    for w, k in zip(weights, ks):
        if w != 0.0:
            out = out + (dt * w) * k
    return out


def rk_step(field: Callable[[float, T], T], y: T, t: float, dt: float, tableau: Tableau) -> T:
    """One step y(t) -> y(t + dt): stage inputs y + dt * sum_j a_ij k_j, then y + dt * sum_i b_i k_i.

    ``field(t, y)`` gives dy/dt; ``y`` is anything with + and scalar * (a float, a tensor).
    Zero coefficients are skipped so Euler costs one evaluation and no extra tensors.
    """
    ks, _ = _stages(field, y, t, dt, tableau.a, tableau.c)
    return _combine(y, dt, tableau.b, ks)


def embedded_step(field: Callable[[float, T], T], y: T, t, dt, pair: EmbeddedPair, k1: T | None = None) -> tuple[T, T, T | None]:
    """One step of an embedded pair by the same executor: (y_new, error, f(y_new) or None).

    y_new is the higher-order solution y + dt sum b_i k_i; error = dt sum (b_i - b_hat_i) k_i,
    the local error estimate; for an FSAL pair y_new is the last stage's input (the same sums in
    the same order, so the same numbers) and f(y_new) is its last stage, the next step's k1.
    """
    ks, last_input = _stages(field, y, t, dt, pair.a, pair.c, k1)
    y_new = last_input if pair.fsal else _combine(y, dt, pair.b, ks)
    error = None
    for w, k in zip(pair.e, ks):
        if w != 0.0:
            term = (dt * w) * k
            error = term if error is None else error + term
    return y_new, error, (ks[-1] if pair.fsal else None)


# --- Error control ------------------------------------------------------------------------------


def error_norm(error: torch.Tensor, y0: torch.Tensor, y1: torch.Tensor, rtol: float, atol: float) -> torch.Tensor:
    """Hairer's RMS error norm, one value per group (the leading axis):

        err = sqrt(mean_i (error_i / sc_i)^2),   sc_i = atol + rtol * max(|y0_i|, |y1_i|),

    the mean over every other axis: all cells and channels of a group's grid. A step is accepted
    when err <= 1. Non-finite values give err = inf (a rejected step).

    Why one norm over the whole grid: the grid is one ODE system of C x H x W unknowns, coupled
    by the perception stencils, and one field evaluation serves every cell, so one dt per step
    for the whole grid is the method the study asks about (a per-cell dt would be a multirate
    method, another discretisation). Why RMS rather than the max over cells: it is the standard
    norm of DOPRI5 (Hairer, Norsett & Wanner, Solving ODEs I, II.4) and scipy's solve_ivp, so
    the tolerances mean what they mean there; it measures the typical local error per unknown.
    Its weakness: on a 128 x 128 x 12 grid a few cells can carry an error well above the
    tolerance while the RMS stays below 1.
    """
    sc = torch.maximum(y0.abs(), y1.abs()) * rtol + atol
    err = (error / sc).square().flatten(1).mean(1).sqrt()
    return torch.where(torch.isfinite(err), err, torch.full_like(err, math.inf))


@dataclass(frozen=True)
class Controller:
    """The standard step-size controller (Hairer, Norsett & Wanner I, II.4; their DOPRI5 code).

    After a step of size h with error norm err (error_norm), with q = the lower order of the pair:
    - accepted (err <= 1): h_next = h * clip(safety * err^(-alpha) * err_prev^beta, fac_min, fac_max),
      alpha = 1 / (q + 1) - 0.75 beta; no growth (fac_max = 1) on the step after a rejection;
    - rejected (err > 1): retried with h * max(fac_min, safety * err^(-alpha));
    then clipped to dt_max. beta = 0 is the classical (I) controller; beta > 0 the PI controller
    (Gustafsson; Hairer suggests 0.04 for DOPRI5). A rejected step whose retry would fall below
    dt_min raises StepSizeTooSmall.
    """

    rtol: float = 1e-3  # relative tolerance
    atol: float = 1e-6  # absolute tolerance
    dt_min: float = 1e-4  # a rejected step may not retry below this
    dt_max: float = 10.0  # the largest step
    safety: float = 0.9  # the factor on the optimal step size
    fac_min: float = 0.2  # the smallest factor on dt per step
    fac_max: float = 10.0  # the largest factor on dt per step
    beta: float = 0.0  # PI control: 0 is the plain (I) controller

    def __post_init__(self) -> None:
        for name in ("rtol", "atol", "dt_min", "dt_max"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        if not self.dt_min < self.dt_max:
            raise ValueError(f"dt_min must be below dt_max, got {self.dt_min} and {self.dt_max}")
        if not (0 < self.safety <= 1 and 0 < self.fac_min < 1 < self.fac_max < math.inf and 0 <= self.beta <= 0.2):
            raise ValueError("need 0 < safety <= 1, 0 < fac_min < 1 < fac_max (finite) and 0 <= beta <= 0.2")

    def alpha(self, pair: EmbeddedPair) -> float:
        return 1.0 / (min(pair.order, pair.embedded_order) + 1) - 0.75 * self.beta

    def accepted_factor(self, err: torch.Tensor, err_prev: torch.Tensor, after_reject: torch.Tensor, pair: EmbeddedPair) -> torch.Tensor:
        fac = self.safety * err.clamp_min(1e-10).pow(-self.alpha(pair)) * err_prev.pow(self.beta)
        upper = torch.where(after_reject, torch.ones_like(fac), torch.full_like(fac, self.fac_max))
        return torch.minimum(fac.clamp_min(self.fac_min), upper)

    def rejected_factor(self, err: torch.Tensor, pair: EmbeddedPair) -> torch.Tensor:
        return (self.safety * err.pow(-self.alpha(pair))).clamp_min(self.fac_min)


class StepSizeTooSmall(ValueError):
    """The controller would retry a rejected step below dt_min."""

    def __init__(self, message: str, group: int, t: float):
        super().__init__(message)
        self.group, self.t = group, t


def _rms(v: torch.Tensor, sc: torch.Tensor) -> torch.Tensor:
    return (v / sc).square().flatten(1).mean(1).sqrt().double().cpu()


def _column(values: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    """Per-group numbers as a tensor broadcastable to like ([n, 1, 1, ...]), in like's dtype and device."""
    return values.to(device=like.device, dtype=like.dtype).view(-1, *([1] * (like.dim() - 1)))


def initial_dt(field: Callable, t0: torch.Tensor, y0: torch.Tensor, f0: torch.Tensor, pair: EmbeddedPair, ctrl: Controller) -> torch.Tensor:
    """The first step size of every group (Hairer, Norsett & Wanner I, II.4, "starting step size";
    scipy's select_initial_step): one extra field evaluation. Returns [n] float64 on the CPU."""
    sc = y0.abs() * ctrl.rtol + ctrl.atol
    d0, d1 = _rms(y0, sc), _rms(f0, sc)
    h0 = torch.where((d0 < 1e-5) | (d1 < 1e-5), torch.full_like(d0, 1e-6), 0.01 * d0 / d1.clamp_min(1e-300)).clamp(max=ctrl.dt_max)
    h0 = h0.to(y0.dtype).double()  # the step the state sees, exactly
    f1 = field(t0 + _column(h0, y0), y0 + _column(h0, y0) * f0)
    d2 = _rms(f1 - f0, sc) / h0
    dm = torch.maximum(d1, d2)
    h1 = torch.where(dm <= 1e-15, (h0 * 1e-3).clamp_min(1e-6), (0.01 / dm.clamp_min(1e-300)).pow(1.0 / (pair.order + 1)))
    return torch.minimum(100 * h0, h1).clamp(ctrl.dt_min, ctrl.dt_max)


LAND_STRETCH = 1.01  # a step within 1% of the next stop time is stretched to land on it (as DOPRI5 does at its end)


@dataclass
class Attempt:
    """What one call of AdaptiveIntegrator.attempt did, per group it moved."""

    groups: torch.Tensor  # [m] long: the groups that tried a step
    dt: torch.Tensor  # [m] float64: the step each tried (exactly the value the state saw)
    error: torch.Tensor  # [m] float64: the error norm of each
    accepted: torch.Tensor  # [m] bool
    shortened: torch.Tensor  # [m] bool: the step was cut to land on the stop time


class AdaptiveIntegrator:
    """Integrates n independent groups (the leading axis of y; in the evaluation one group is one
    run of one model, a whole grid) with an embedded pair, one step size per group per step.

    Every group has its own time, step size, error history and counts: a group's trajectory
    depends only on its own error norms, never on the other groups of the batch. `attempt(t_stop)`
    tries one step for every active group whose time is before t_stop, shortened to land exactly
    on t_stop; accepted groups advance, rejected ones stay and retry with a smaller step.
    `field_for(groups)` gives the field for the states of those groups (a list of group indices),
    so groups that wait (at t_stop, or stopped) cost nothing.
    After a step shortened to land on a stop time, the next step tries the size the controller
    wanted before the cut; such steps are kept apart in `history` so the statistics of the step
    size the controller chose are not skewed by the stop times.
    """

    def __init__(
        self, field_for: Callable[[list[int]], Callable], y0: torch.Tensor, pair: EmbeddedPair, ctrl: Controller, t0: float = 0.0, first_dt: float | None = None
    ):
        """first_dt: the first step size of every group (clipped to [dt_min, dt_max]); None: initial_dt's choice."""
        n = y0.shape[0]
        self.field_for, self.pair, self.ctrl = field_for, pair, ctrl
        self.evaluations = 0  # field calls, each on the groups that needed one
        self.y = y0.clone()
        self.t = torch.full((n,), float(t0), dtype=torch.float64)
        self.active = torch.ones(n, dtype=torch.bool)  # groups still integrated (the caller may stop some)
        field = self._counted(list(range(n)))
        self.k1 = field(_column(self.t, y0), self.y)  # f(t, y) of every group, kept up to date
        if first_dt is None:
            self.dt = initial_dt(field, _column(self.t, y0), self.y, self.k1, pair, ctrl)  # the step each group tries next
        else:
            self.dt = torch.full((n,), float(first_dt), dtype=torch.float64).clamp(ctrl.dt_min, ctrl.dt_max)
        self.first_dt = self.dt.clone()
        self.err_prev = torch.ones(n, dtype=torch.float64)
        self.after_reject = torch.zeros(n, dtype=torch.bool)
        self.accepted = torch.zeros(n, dtype=torch.long)
        self.rejected = torch.zeros(n, dtype=torch.long)
        self.history: list[list[tuple[float, bool]]] = [[] for _ in range(n)]  # accepted (dt, chosen by the controller, not cut)

    def _counted(self, groups: list[int]) -> Callable:
        field = self.field_for(groups)

        def counted(t, y):
            self.evaluations += 1
            return field(t, y)

        return counted

    def attempt(self, t_stop: float = math.inf) -> Attempt | None:
        """One step for every active group before t_stop; None when there is none."""
        moving = self.active & (self.t < t_stop)
        if not moving.any():
            return None
        idx = moving.nonzero().flatten()
        whole = len(idx) == len(self.t)
        t, wanted = self.t[idx], self.dt[idx]
        remaining = t_stop - t
        land = remaining <= LAND_STRETCH * wanted
        h = torch.where(land, remaining, wanted).to(self.y.dtype).double()
        dev_idx = idx.to(self.y.device)
        y = self.y if whole else self.y[dev_idx]
        k1 = self.k1 if whole else self.k1[dev_idx]
        field = self._counted(idx.tolist())
        y_new, error, k_last = embedded_step(field, y, _column(t, y), _column(h, y), self.pair, k1)
        err = error_norm(error, y, y_new, self.ctrl.rtol, self.ctrl.atol).double().cpu()
        ok = err <= 1.0
        shortened = land & (h < wanted)
        ctrl = self.ctrl
        grown = h * ctrl.accepted_factor(err, self.err_prev[idx], self.after_reject[idx], self.pair)
        next_ok = torch.where(shortened, wanted, grown).clamp(ctrl.dt_min, ctrl.dt_max)
        retry = h * ctrl.rejected_factor(err, self.pair)
        # ~(retry >= dt_min), not retry < dt_min: a NaN step size (from a NaN state) is stuck too.
        if (stuck := ~ok & ~(retry >= ctrl.dt_min)).any():
            i = int(stuck.nonzero()[0])
            g, tg = int(idx[i]), float(t[i])
            raise StepSizeTooSmall(
                f"{self.pair.name}: the step size would fall below dt_min = {ctrl.dt_min:g} at t = {tg:.6g} "
                f"(error {float(err[i]):.3g} x the tolerance at dt = {float(h[i]):.3g}, rtol {ctrl.rtol:g}, atol {ctrl.atol:g})", g, tg,
            )  # fmt: skip
        okc = _column(ok, y).bool()
        y_out = torch.where(okc, y_new, y)
        if self.pair.fsal:
            k1_out = torch.where(okc, k_last, k1)
        else:
            k1_out = k1.clone()
            if ok.any():
                acc = ok.nonzero().flatten()
                dacc = acc.to(y.device)
                k1_out[dacc] = self._counted(idx[acc].tolist())(_column(t[acc] + h[acc], y), y_new[dacc])
        if whole:
            self.y, self.k1 = y_out, k1_out
        else:
            self.y[dev_idx], self.k1[dev_idx] = y_out, k1_out
        self.t[idx] = torch.where(ok, torch.where(land, torch.full_like(t, t_stop), t + h), t)
        self.dt[idx] = torch.where(ok, next_ok, retry.clamp(max=ctrl.dt_max))
        self.err_prev[idx] = torch.where(ok, err.clamp_min(1e-4), self.err_prev[idx])
        self.after_reject[idx] = ~ok
        self.accepted[idx] += ok.long()
        self.rejected[idx] += (~ok).long()
        for g, hh, a, s in zip(idx.tolist(), h.tolist(), ok.tolist(), shortened.tolist()):
            if a:
                self.history[g].append((hh, not s))
        return Attempt(idx, h, err, ok, shortened)

    def advance_to(self, t_stop: float) -> None:
        """Attempt steps until every active group has reached t_stop."""
        while self.attempt(t_stop) is not None:
            pass

    def dt_stats(self, group: int) -> dict:
        """accepted and rejected step counts, and the median, smallest and largest accepted dt the
        controller chose (steps cut to land on a stop time left out, unless there are only those)."""
        hist = self.history[group]
        chosen = [h for h, free in hist if free] or [h for h, _ in hist]
        arr = torch.tensor(chosen, dtype=torch.float64) if chosen else torch.full((1,), math.nan, dtype=torch.float64)
        return {
            "accepted": int(self.accepted[group]), "rejected": int(self.rejected[group]),
            "dt_median": float(arr.quantile(0.5)), "dt_min": float(arr.min()), "dt_max": float(arr.max()),
        }  # fmt: skip


def solve_adaptive(field: Callable, y0: torch.Tensor, t_end: float, pair: EmbeddedPair, ctrl: Controller, t0: float = 0.0) -> AdaptiveIntegrator:
    """Integrate the groups of y0 (leading axis) from t0 to t_end; the integrator holds the result."""
    integ = AdaptiveIntegrator(lambda _groups: field, y0, pair, ctrl, t0)
    integ.advance_to(t_end)
    return integ
