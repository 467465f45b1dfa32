"""The study's figures: loss versus dt per train/test pair, and a grid of synthesized textures."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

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
    fig.savefig(path, dpi=90)
    plt.close(fig)


def texture_grid(images_dirs: list[Path], models: list[str], solvers: list[str], dts: list[float], path: Path, adaptive: list[str] = ()) -> None:
    """Rows = models, columns = (test solver, dt), then the adaptive test solvers: the final state of run 0,
    from the first of images_dirs that holds it (one per nca-eval output the tables merge)."""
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
            panel.set_xticks([])
            panel.set_yticks([])
            if i == 0:
                panel.set_title(f"{s}\nexact" if d is None else f"{s}\ndt={d:g}", fontsize=7)
            if j == 0:
                panel.set_ylabel(m, fontsize=6, rotation=0, ha="right", va="center")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
