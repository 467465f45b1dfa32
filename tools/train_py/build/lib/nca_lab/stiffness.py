"""How stiff a learned field is where it grows its texture, and which step each solver can take there.

Why: Table II shows models trained with RK4 (or Heun) blowing up under Euler at dt 1 while the
exact flow (dopri5) grows their texture. The frozen-Jacobian view explains that kind of failure:
near the grown state s*, a small perturbation e evolves as de/dt = J e with J = df/ds(s*). One
explicit Runge-Kutta step multiplies an eigenmode of J (eigenvalue lam) by R(dt lam), the
method's stability polynomial, R(z) = 1 + sum_k (b . A^(k-1) . 1) z^k. Euler has R(z) = 1 + z;
the mode grows under the solver when |R(dt lam)| > 1. For a decaying mode (Re lam < 0) that is a
failure of the solver, not of the flow, whose factor is |exp(dt lam)| < 1.

What is measured, per model: the grown state s* (its training solver at dt 1 for `horizon` time
units, one run from the evaluation's seeded noise); two sets of eigenvalues of J, found by ARPACK
on Jacobian-vector products in float64 (no Jacobian is ever formed): those of largest magnitude
(the stiff modes, which bound every solver's step) and those of largest imaginary part (the
oscillatory modes: Euler's and Heun's stability regions miss the imaginary axis, so a weakly
damped oscillation lam = a + ib grows under Euler as soon as dt > 2|a| / |lam|^2). Then, per
solver, dt_stable: the largest step at which one step lets none of these decaying modes grow.
The study's dt above a model's dt_stable predicts that the solver amplifies a mode the flow damps.

Limits, said where the numbers are shown: s* is not an equilibrium (the texture moves, f(s*) != 0;
its RMS is reported), so this is a local, linear picture; only the modes the two searches find
are seen (a mode of middling size and damping can bind first); and modes the flow itself
amplifies (Re lam >= 0, the near-neutral ones of a texture that can shift) are left out of
dt_stable.

The grown state costs a full run and the two searches a few hundred Jacobian-vector products, some
minutes per 64 px model on a CPU; with `cache` each model's row is kept and reused while its weights
and every setting stay the same, so a rerun on a growing zoo computes only the new models.
"""

from __future__ import annotations

import copy
import json
import math
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigs

from .atomic_file import save_figure, write_atomic, write_csv
from .checkpoint_import import load_any_model
from .eval_cache import weights_digest
from .eval_models import model_label
from .eval_results import read_results
from .model import NoiseNCA
from .stability import amplification, format_eigenvalues, real_axis_limit, row_eigenvalues, stable_dt
from .stiffness_points import write_points
from .tableaux import get_tableau




@dataclass
class StiffnessConfig:
    models: list[str] = field(default_factory=list)  # model folders, model.json or checkpoints
    out: str = "runs/stiffness"  # output folder (stiffness.csv, stiffness.md)
    solvers: tuple[str, ...] = ("euler", "heun", "rk4")  # fixed-step solvers whose dt_stable is given
    horizon: float = 1000.0  # time units grown (training solver, dt 1) before the Jacobian is taken
    size: int = 64  # grid side
    seed: int = 7  # seeded noise of the grown run (nca-eval's default seed)
    eigenvalues: int = 8  # eigenvalues per search (largest magnitude; largest imaginary part)
    tol: float = 1e-5  # ARPACK's relative tolerance on the eigenvalues
    cache: str = ""  # a folder of each model's row, reused while its weights and these settings are unchanged ("": none)
    against: str = ""  # nca-eval results (its folder, results.json or results.csv): each fixed-step point's largest |R| and outcome in stiffness_points.* ("": none)


def grown_state(model: NoiseNCA, solver: str, cfg: StiffnessConfig) -> torch.Tensor:
    s = model.seed(cfg.seed, 1, cfg.size, cfg.size)
    with torch.no_grad():
        return model.rollout(s, get_tableau(solver), 1.0, max(1, round(cfg.horizon)))


def jacobian_operator(model: NoiseNCA, state: torch.Tensor) -> LinearOperator:
    """df/ds at `state` as a matrix-free operator: Jacobian-vector products of the reference field
    (plain autograd modules) on a float64 copy of the model, built once for every search."""
    m = copy.deepcopy(model).double()
    s0 = state.detach().double().contiguous()
    shape, n = s0.shape, s0.numel()

    def matvec(v: np.ndarray) -> np.ndarray:
        tangent = torch.from_numpy(np.ascontiguousarray(v, dtype=np.float64)).view(shape)
        _, out = torch.func.jvp(m.field_reference, (s0,), (tangent,))
        return out.detach().reshape(-1).numpy()

    return LinearOperator((n, n), matvec=matvec, dtype=np.float64)


def jacobian_eigenvalues(op: LinearOperator, k: int, tol: float, which: str) -> np.ndarray:
    """k eigenvalues of the Jacobian operator: `which` is ARPACK's choice, LM (largest magnitude)
    or LI (largest imaginary part)."""
    n = op.shape[0]
    if k >= n - 1:
        raise ValueError(f"{k} eigenvalues is too many for a state of {n} values (ARPACK needs fewer than n - 1)")
    try:
        return eigs(op, k=k, which=which, tol=tol, return_eigenvectors=False, v0=np.ones(n) / math.sqrt(n))
    except ArpackNoConvergence as e:
        raise ValueError(f"ARPACK found {len(e.eigenvalues)} of {k} eigenvalues ({which}); raise --tol") from None


def model_stiffness(path: str, cfg: StiffnessConfig) -> dict:
    """One model's row: its grown state's field RMS, its largest eigenvalues and each solver's
    dt_stable; from cfg.cache when it holds this model's row for the same weights and settings."""
    model, meta = load_any_model(path)
    solver = meta.get("solver")
    if not solver:
        raise ValueError(f"{path}: its training solver is not recorded; the grown state needs it")
    if not cfg.cache:
        return _measure(path, model, solver, cfg)
    saved = Path(cfg.cache) / f"{model_label(path)}.json"
    settings = {k: v for k, v in asdict(cfg).items() if k not in ("models", "out", "cache", "against")}
    # Through JSON, so that tuples compare equal to the lists read back.
    key = json.loads(json.dumps({"weights": weights_digest(model), "train_solver": solver, **settings}))
    row = _cached_row(saved, key)
    if row is None:
        row = _measure(path, model, solver, cfg)
        saved.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(saved, json.dumps({"key": key, "row": row}))
    return row


def _cached_row(saved: Path, key: dict) -> dict | None:
    """The row saved under the same key, or None; an unreadable file is named in a warning and
    measured again (and replaced)."""
    if not saved.exists():
        return None
    try:
        data = json.loads(saved.read_text())
        return data["row"] if data["key"] == key else None
    except (OSError, ValueError, KeyError, TypeError) as e:
        warnings.warn(f"{saved} is unreadable ({type(e).__name__}: {e}); measuring the model again")
        return None


def _measure(path: str, model: NoiseNCA, solver: str, cfg: StiffnessConfig) -> dict:
    """The measurement itself: grow, linearise, search the two eigenvalue sets, scan each dt_stable."""
    state = grown_state(model, solver, cfg)
    if not torch.isfinite(state).all():
        raise ValueError(f"{path}: the state overflowed under its own training solver ({solver}, dt 1) within {cfg.horizon:g} time units; there is no grown texture to linearise at")
    with torch.no_grad():
        f_rms = float(model.field(state).pow(2).mean().sqrt())
    op = jacobian_operator(model, state)
    big = jacobian_eigenvalues(op, cfg.eigenvalues, cfg.tol, "LM")
    # The largest |lam| bounds the step for stiff decay; the most oscillatory modes bound it for
    # Euler and Heun, whose stability regions miss the imaginary axis (docstring above).
    wavy = jacobian_eigenvalues(op, cfg.eigenvalues, cfg.tol, "LI")
    lams = np.concatenate([big, wavy])
    top, osc = big[np.argmax(np.abs(big))], wavy[np.argmax(np.abs(wavy.imag))]
    row = {
        "model": model_label(path),
        "train_solver": solver,
        "field_rms": f_rms,
        "lam_abs_max": float(abs(top)),
        "lam_top_real": float(top.real),
        "lam_top_imag": float(abs(top.imag)),
        "osc_real": float(osc.real),
        "osc_imag": float(abs(osc.imag)),
        "max_real": float(lams.real.max()),
        "eigenvalues_lm": format_eigenvalues(big),
        "eigenvalues_li": format_eigenvalues(wavy),
    }
    for s in cfg.solvers:
        row[f"dt_stable_{s}"] = stable_dt(get_tableau(s), lams)
    return row


def _columns(cfg: StiffnessConfig) -> list[str]:
    head = ["model", "train_solver", "field_rms", "lam_abs_max", "lam_top_real", "lam_top_imag", "osc_real", "osc_imag", "max_real"]
    return head + [f"dt_stable_{s}" for s in cfg.solvers] + ["eigenvalues_lm", "eigenvalues_li"]


def markdown(rows: list[dict], cfg: StiffnessConfig) -> str:
    solvers = list(cfg.solvers)
    lines = [
        "# Stiffness of the learned fields at their grown texture (nca-stiffness)",
        "",
        f"Each model grown with its training solver at dt 1 for {cfg.horizon:g} time units on a {cfg.size} px grid "
        f"(seed {cfg.seed}); then, of the Jacobian df/ds there (ARPACK, float64), the {cfg.eigenvalues} eigenvalues "
        f"of largest magnitude and the {cfg.eigenvalues} of largest imaginary part. `dt stable SOLVER`: the largest "
        "step at which one SOLVER step lets none of those decaying modes grow (|R(dt lam)| <= 1). The state is not an "
        "equilibrium (`f rms` says how far), so this is a local, linear picture; tools/train_py/nca_lab/stiffness.py "
        "explains it and its limits. `stiffness.png`: the eigenvalues over the stability regions at dt 1.",
        "",
        "| model | training solver | f rms | largest abs(lam) | its Re, abs(Im) | most oscillatory: Re, Im | largest Re found | "
        + " | ".join(f"dt stable {s}" for s in solvers) + " |",
        "|---|---|---:|---:|---:|---:|---:|" + "---:|" * len(solvers),
    ]
    for r in rows:
        cells = [f"{r[f'dt_stable_{s}']:.3f}" for s in solvers]
        lines.append(
            f"| {r['model']} | {r['train_solver']} | {r['field_rms']:.2e} | {r['lam_abs_max']:.3f} | "
            f"{r['lam_top_real']:.3f}, {r['lam_top_imag']:.3f} | {r['osc_real']:.3f}, {r['osc_imag']:.3f} | {r['max_real']:.3f} | "
            + " | ".join(cells) + " |"
        )
    return "\n".join(lines) + "\n"


def plot_spectra(rows: list[dict], path: Path, dt: float = 1.0) -> None:
    """One panel per training solver: dt times the eigenvalues found of each of its models (a
    colour and marker per model), over the stability regions (|R(z)| <= 1, shaded, their
    boundaries drawn) of Euler, Heun and RK4. A point outside a solver's region is a mode that
    solver amplifies at this dt. Dotted verticals mark where the regions end on the real axis
    (Euler and Heun at -2, RK4 at -2.785): a real mode left of -2 is amplified by Euler and,
    slightly more, by Heun. Rows may come from run_stiffness or from stiffness.csv."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    order = [s for s in ("euler", "heun", "rk4") if any(r["train_solver"] == s for r in rows)]
    order += sorted({r["train_solver"] for r in rows} - set(order))
    lams = {r["model"]: row_eigenvalues(r) * dt for r in rows}
    reach = max([3.2] + [float(np.abs(z).max()) * 1.1 for z in lams.values() if z.size])
    x, y = np.meshgrid(np.linspace(-reach, 0.6, 500), np.linspace(-reach, reach, 500))
    styles = {"euler": "tab:red", "heun": "tab:orange", "rk4": "tab:blue"}
    regions = {name: amplification(get_tableau(name), x + 1j * y) for name in styles}
    names = sorted({r["model"].split("-")[0] for r in rows})
    colors = {n: plt.get_cmap("tab10")(i % 10) for i, n in enumerate(names)}
    markers = {n: "os^DvP*X"[i % 8] for i, n in enumerate(names)}
    fig, panels = plt.subplots(1, len(order), figsize=(4.3 * len(order), 5.3), squeeze=False)
    for i, (panel, solver) in enumerate(zip(panels[0], order)):
        for name, color in styles.items():
            panel.contourf(x, y, regions[name], levels=[0, 1.0], colors=[color], alpha=0.07)
            panel.contour(x, y, regions[name], levels=[1.0], colors=color, linewidths=1.6)
            panel.plot([], [], color=color, lw=1.6, label=f"{name}: |R| = 1")  # contour sets carry no legend entry
            panel.axvline(real_axis_limit(name) * 1.0, color=color, lw=0.8, ls=":")
        for r in rows:
            if r["train_solver"] != solver:
                continue
            z, tex = lams[r["model"]], r["model"].split("-")[0]
            panel.scatter(z.real, z.imag, s=34, marker=markers[tex], color=colors[tex], edgecolors="black", linewidths=0.4, zorder=3)
        panel.axhline(0, color="0.6", lw=0.5)
        panel.axvline(0, color="0.6", lw=0.5)
        panel.set_title(f"{solver}-trained fields: dt lam at dt = {dt:g}", fontsize=11)
        panel.set_xlabel("Re(dt lam)")
        panel.set_ylabel("Im(dt lam)")
        panel.set_xlim(-reach, 0.6)
        panel.set_ylim(-reach, reach)
        panel.set_aspect("equal")
        if i == 0:
            panel.legend(fontsize=7, loc="upper left", framealpha=0.9)
    handles = [plt.Line2D([], [], ls="", marker=markers[n], color=colors[n], markeredgecolor="black", markeredgewidth=0.4, ms=7) for n in names]
    fig.legend(handles, names, loc="lower center", ncol=min(len(names), 8), fontsize=8, frameon=False, bbox_to_anchor=(0.5, 0.045))
    fig.text(0.5, 0.01, "Dotted: where each region ends on the real axis (Euler and Heun -2, RK4 -2.785). "
             "A mode outside a solver's boundary grows under one step of it.", ha="center", fontsize=8)  # fmt: skip
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    save_figure(fig, path, dpi=100)
    plt.close(fig)


def run_stiffness(cfg: StiffnessConfig) -> list[dict]:
    if not cfg.models:
        raise ValueError("no models given")
    if cfg.eigenvalues < 1 or cfg.size < 3 or cfg.horizon < 0 or not 0 < cfg.tol < 1:
        raise ValueError("--eigenvalues must be at least 1, --size at least 3, --horizon at least 0 and --tol in (0, 1)")
    for s in cfg.solvers:
        get_tableau(s)  # an unknown solver is an error before any work
    eval_rows = read_results(cfg.against) if cfg.against else None  # so is an unreadable results file
    if eval_rows is not None and not {model_label(p) for p in cfg.models} & {r["model"] for r in eval_rows}:
        raise ValueError(f"{cfg.against} holds none of these models; were they evaluated under the same names?")
    rows = [model_stiffness(p, cfg) for p in cfg.models]
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "stiffness.csv", rows, _columns(cfg))
    write_atomic(out / "stiffness.md", markdown(rows, cfg))
    plot_spectra(rows, out / "stiffness.png")
    if eval_rows is not None:

        write_points(rows, eval_rows, out)
    return rows
