"""How far the states of one model's runs lie apart under different test integrators: the
reference-flow validation's part (a) (docs/results/README.md, "Which flow is the exact one").

Every setting starts from the same seeded states (the evaluation's seeds) and is sampled at the
same times (every `every` time units up to `until`; the fixed-step solvers land there exactly
when dt divides `every`, the adaptive ones always). At each sample time, the RMS over every cell,
channel and run of the difference from the reference setting's state, and the reference state's
own RMS for scale. `separated_at` is the first sample time where the difference exceeds
SEPARATED (a tenth) of that RMS: past it the two integrations no longer follow one trajectory.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import torch

from .model import NoiseNCA
from .solvers import AdaptiveIntegrator, Controller
from .stack import ModelStack
from .tableaux import check_test_solver, get_pair, get_tableau, is_adaptive

SEPARATED = 0.1


@dataclass(frozen=True)
class Setting:
    """One test integrator: a fixed-step solver at dt, or an adaptive one at (rtol, atol)."""

    solver: str
    dt: float | None = None
    rtol: float | None = None
    atol: float | None = None

    @property
    def label(self) -> str:
        return f"{self.solver} rtol={self.rtol:g}" if is_adaptive(self.solver) else f"{self.solver} dt={self.dt:g}"

    def matches(self, row: dict) -> bool:
        """Whether an nca-eval row was made with this setting."""
        if row["test_solver"] != self.solver:
            return False
        if is_adaptive(self.solver):
            return row.get("rtol") is not None and math.isclose(row["rtol"], self.rtol) and math.isclose(row["atol"], self.atol)
        return row["dt"] is not None and math.isclose(row["dt"], self.dt)


def sample_times(until: float, every: float) -> list[float]:
    return [every * j for j in range(1, int(round(until / every)) + 1)]


@torch.no_grad()
def states_at(model: NoiseNCA, setting: Setting, seed: int, runs: int, size: int, times: list[float], dt_min: float = 1e-4, dt_max: float = 10.0) -> torch.Tensor:
    """[len(times), runs, C, H, W]: the runs' states at each sample time under one setting."""
    stack = ModelStack([model])
    x = model.seed(seed, runs, size, size).contiguous(memory_format=torch.channels_last)
    out = []
    if not is_adaptive(setting.solver):
        tableau, t_steps = get_tableau(setting.solver), 0
        for t in times:
            target = round(t / setting.dt)
            if not math.isclose(target * setting.dt, t, rel_tol=1e-9):
                raise ValueError(f"{setting.label} does not land on the sample time {t:g}; pick a dt that divides the sampling interval")
            for _ in range(target - t_steps):
                x = stack.step(x, tableau, setting.dt)
            t_steps = target
            out.append(x.clone())
        return torch.stack(out)
    ctrl = Controller(rtol=setting.rtol, atol=setting.atol, dt_min=dt_min, dt_max=dt_max)
    integ = AdaptiveIntegrator(lambda groups: (lambda _t, y: ModelStack([model] * len(groups)).field(y)), x, get_pair(setting.solver), ctrl)
    for t in times:
        while integ.attempt(t) is not None:
            pass
        out.append(integ.y.clone())
    return torch.stack(out)


def rms(x: torch.Tensor) -> torch.Tensor:
    """RMS over everything but the leading (time) axis."""
    return x.double().pow(2).flatten(1).mean(1).sqrt()


def compare_to_reference(model: NoiseNCA, settings: list[Setting], reference: Setting, seed: int, runs: int, size: int,
                         until: float = 50.0, every: float = 1.0) -> list[dict]:  # fmt: skip
    """One row per setting and sample time: the RMS difference from the reference's state."""
    times = sample_times(until, every)
    ref = states_at(model, reference, seed, runs, size, times)
    ref_rms = rms(ref)
    rows = []
    for s in settings:
        diff = rms(states_at(model, s, seed, runs, size, times) - ref)
        rows += [{"setting": s.label, "t": t, "rms_diff": float(d), "ref_rms": float(r)} for t, d, r in zip(times, diff, ref_rms)]
    return rows


def separated_at(rows: list[dict]) -> float | None:
    """The first sample time at which one setting's difference exceeds SEPARATED of the reference's RMS."""
    return next((r["t"] for r in sorted(rows, key=lambda r: r["t"]) if not r["rms_diff"] <= SEPARATED * r["ref_rms"]), None)


# The reference-flow validation's settings (docs/results/README.md): dopri5 at three tolerances,
# atol scaled with rtol; bs3; RK4 at the study's finest step and half of it. The tightest
# dopri5 is what the others are measured against.
VALIDATION_SETTINGS = [
    Setting("dopri5", rtol=1e-3, atol=1e-6), Setting("dopri5", rtol=1e-4, atol=1e-7), Setting("dopri5", rtol=1e-5, atol=1e-8),
    Setting("bs3", rtol=1e-4, atol=1e-7), Setting("rk4", dt=0.1), Setting("rk4", dt=0.05),
]  # fmt: skip
VALIDATION_REFERENCE = Setting("dopri5", rtol=1e-5, atol=1e-8)
# The ladder the reference is chosen from, loosest first (reference_flow.choose_reference).
VALIDATION_LADDER = VALIDATION_SETTINGS[:3]
TRAJECTORY_COLUMNS = ["model", "texture", "train_solver", "setting", "t", "rms_diff", "ref_rms"]


def read_trajectories(path: Path) -> list[dict]:
    """nca-trajectories' rows from its output folder or its trajectories.csv."""
    p = path / "trajectories.csv" if path.is_dir() else path
    try:
        with open(p, newline="") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames != TRAJECTORY_COLUMNS:
                raise ValueError(f"{p} is not an nca-trajectories file: its columns are {reader.fieldnames}")
            return [{**r, "t": float(r["t"]), "rms_diff": float(r["rms_diff"]), "ref_rms": float(r["ref_rms"])} for r in reader]
    except FileNotFoundError:
        raise FileNotFoundError(f"no trajectories at {p}; run nca-trajectories first") from None


def parse_setting(text: str) -> Setting:
    """'rk4:0.05' (a fixed-step solver and its dt) or 'dopri5:1e-4:1e-7' (an adaptive one, rtol, atol)."""
    parts = text.split(":")
    try:
        check_test_solver(parts[0])
        numbers = [float(p) for p in parts[1:]]
    except (ValueError, KeyError) as e:
        raise ValueError(f"setting {text!r}: {e}") from None
    if not all(math.isfinite(v) and v > 0 for v in numbers):
        raise ValueError(f"setting {text!r}: dt, rtol and atol must be positive and finite")
    if is_adaptive(parts[0]):
        if len(numbers) != 2:
            raise ValueError(f"setting {text!r}: an adaptive solver takes SOLVER:RTOL:ATOL")
        return Setting(parts[0], rtol=numbers[0], atol=numbers[1])
    if len(numbers) != 1:
        raise ValueError(f"setting {text!r}: a fixed-step solver takes SOLVER:DT")
    return Setting(parts[0], dt=numbers[0])
