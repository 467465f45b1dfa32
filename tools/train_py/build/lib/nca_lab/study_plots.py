"""The study's figures: loss versus dt per train/test pair, the paired effect sizes of Table IV
with their bootstrap intervals, and a grid of synthesized textures with the diverged runs named."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from .atomic_file import save_figure  # noqa: E402
from .study_primary import PRIMARY, bootstrap_median_ci  # noqa: E402
from .study_tables import Axes, converged_scores  # noqa: E402


def plot_loss_vs_dt(points: dict, ax: Axes, path: Path) -> None:
    """One panel per (train, test) pair: thin line per texture, thick line the mean; x marks divergence.
    The loss axis is logarithmic when every score is positive: a collapsed model (loss in the tens)
    would otherwise flatten the differences of a few percent between the others."""
    scores = [p.score for p in points.values() if not p.diverged and math.isfinite(p.score)]
    log_loss = bool(scores) and min(scores) > 0
    fig, grid = plt.subplots(len(ax.train), len(ax.test), figsize=(3.2 * len(ax.test), 2.6 * len(ax.train)), squeeze=False, sharex=True, sharey=True)
    for i, tr in enumerate(ax.train):
        for j, te in enumerate(ax.test):
            panel = grid[i][j]
            mean = []
            for t in ax.textures:
                ys = [points.get((t, tr, te, dt)) for dt in ax.dts]
                label = t if (i, j) == (0, 0) else None  # one legend, in the first panel
                panel.plot(ax.dts, [p.score if p else math.nan for p in ys], lw=0.7, alpha=0.5, label=label)
                for dt, p in zip(ax.dts, ys):
                    if p and p.diverged:  # at the top edge: x in data units, y in axes units
                        panel.plot([dt], [0.95], "rx", transform=panel.get_xaxis_transform())
            for dt in ax.dts:
                s = converged_scores(points, ax, tr, te, dt)
                mean.append(np.mean(s) if s else math.nan)
            panel.plot(ax.dts, mean, "k-o", lw=2, ms=3)
            panel.set_xscale("log")
            if log_loss:
                panel.set_yscale("log")
            if (i, j) == (0, 0) and ax.textures:
                panel.legend(fontsize=6, loc="upper left")
            panel.set_title(f"train {tr} / test {te}", fontsize=9)
            if j == 0:
                panel.set_ylabel("loss")
            if i == len(ax.train) - 1:
                panel.set_xlabel("dt")
    fig.tight_layout()
    save_figure(fig, path, dpi=90)
    plt.close(fig)


def plot_effect_sizes(points: dict, ax: Axes, path: Path) -> None:
    """Table IV as effect sizes: one panel per pair of training solvers (A, B), one row per test
    solver and dt; each texture's paired relative difference (B - A) / A as a dot, the median over
    textures with its 95% paired bootstrap interval as a bar (study_primary.bootstrap_median_ci).
    Left of 0: B scores lower. A texture where either model diverged is left out (n says how many
    remain). The pre-registered primary comparison is drawn in black. A linear axis in percent:
    the few-percent effects the log axis of loss_vs_dt.png hides."""
    pairs = [(a, b) for i, a in enumerate(ax.train) for b in ax.train[i + 1 :]]
    rows = [(te, dt) for te in ax.test for dt in ax.dts]
    if not pairs or not rows:
        return
    fig, grid = plt.subplots(1, len(pairs), figsize=(4.2 * len(pairs), 0.42 * len(rows) + 1.6), squeeze=False, sharey=True)
    for panel, (a, b) in zip(grid[0], pairs):
        for y, (te, dt) in enumerate(rows):
            la, lb = [], []
            for t in ax.textures:
                pa, pb = points.get((t, a, te, dt)), points.get((t, b, te, dt))
                if pa and pb and not (math.isnan(pa.score) or math.isnan(pb.score)):
                    la.append(pa.score)
                    lb.append(pb.score)
            if not la:
                continue
            d = 100 * (np.array(lb) - np.array(la)) / np.array(la)
            primary = (a, b, te, dt) == (PRIMARY["a"], PRIMARY["b"], PRIMARY["test"], PRIMARY["dt"])
            color = "black" if primary else "tab:blue"
            panel.scatter(np.clip(d, -60, 60), np.full(len(d), y) + np.linspace(-0.18, 0.18, len(d)), s=9, color="0.55", zorder=2)
            med = float(np.median(d))
            if len(la) >= 2:
                low, high, _ = bootstrap_median_ci(la, lb, resamples=2999)
                panel.plot([100 * low, 100 * high], [y, y], color=color, lw=2.2, zorder=3)
            panel.plot([med], [y], "o", color=color, ms=5, zorder=4)
            panel.text(64, y, f"n={len(la)}", fontsize=6, va="center")
        panel.axvline(0, color="0.4", lw=0.8)
        panel.set_xlim(-62, 76)
        panel.set_title(f"{b}-trained vs {a}-trained", fontsize=9)
        panel.set_xlabel(f"(L_{b} - L_{a}) / L_{a}, %  (left: {b}-trained lower)", fontsize=8)
        panel.set_yticks(range(len(rows)))
        panel.set_yticklabels([f"test {te}, dt {dt:g}" for te, dt in rows], fontsize=7)
        panel.invert_yaxis()
    fig.text(0.01, 0.01, "Dots: textures (clipped at +-60%). Bars: median with 95% paired bootstrap CI. Black: the pre-registered primary comparison.", fontsize=7)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    save_figure(fig, path, dpi=100)
    plt.close(fig)


def texture_grid(images_dirs: list[Path], models: list[str], solvers: list[str], dts: list[float], path: Path, adaptive: list[str] = (),
                 diverged: dict[tuple, str] | None = None) -> None:  # fmt: skip
    """Rows = models, columns = (test solver, dt), then the adaptive test solvers: the final state of run 0,
    from the first of images_dirs that holds it (one per nca-eval output the tables merge). A
    point with diverged runs is framed in red and says so (`diverged`: (model, solver, dt) -> text;
    run 0's picture there is where the rollout stopped)."""
    cols = [(s, d) for s in solvers for d in dts] + [(s, None) for s in adaptive]
    if not models or not cols:
        return
    fig, grid = plt.subplots(len(models), len(cols), figsize=(1.3 * len(cols), 1.4 * len(models)), squeeze=False)
    for i, m in enumerate(models):
        for j, (s, d) in enumerate(cols):
            panel = grid[i][j]
            name = f"{m}__{s}.png" if d is None else f"{m}__{s}__dt{d:g}.png"
            f = next((folder / name for folder in images_dirs if (folder / name).exists()), None)
            if f is not None:
                panel.imshow(np.asarray(Image.open(f)))
            note = (diverged or {}).get((m, s, d))
            if note:
                for side in panel.spines.values():
                    side.set_edgecolor("red")
                    side.set_linewidth(2)
                panel.text(0.5, 0.5, note, transform=panel.transAxes, ha="center", va="center", fontsize=5.5, color="white",
                           bbox={"facecolor": "red", "alpha": 0.8, "pad": 1.5, "edgecolor": "none"})  # fmt: skip
            panel.set_xticks([])
            panel.set_yticks([])
            if i == 0:
                panel.set_title(f"{s}\nexact" if d is None else f"{s}\ndt={d:g}", fontsize=7)
            if j == 0:
                panel.set_ylabel(m, fontsize=6, rotation=0, ha="right", va="center")
    fig.tight_layout()
    save_figure(fig, path, dpi=90)
    plt.close(fig)
