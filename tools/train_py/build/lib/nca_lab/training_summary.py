"""What training cost: one row per model from its model.json's training record (solver, size,
iterations, final loss, wall seconds), and the totals per training solver, as CSV and Markdown.
The zoo's study (scripts/study-zoo.sh) writes it next to its tables, so the compute time behind
them is on record."""

from __future__ import annotations

import math
from pathlib import Path

from .atomic_file import write_atomic, write_csv
from .model_format import load_model_file

COLUMNS = ["model", "texture", "solver", "dt", "image_size", "iterations", "final_loss", "seconds", "seconds_per_iteration"]


def training_row(folder: str | Path) -> dict:
    """One model's training record; fields the record lacks (an imported checkpoint) are None."""
    folder = Path(folder)
    _, t = load_model_file(folder)
    seconds, iterations = t.get("seconds"), t.get("iterations")
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not math.isfinite(seconds):
        seconds = None  # the loader does not check this field: a missing or odd one is not a time
    texture = t.get("texture")
    return {
        "model": (folder if folder.is_dir() else folder.parent).name,
        "texture": Path(texture).stem if texture else None,
        "solver": t.get("solver"),
        "dt": t.get("dt"),
        "image_size": t.get("image_size"),
        "iterations": iterations,
        "final_loss": t.get("final_loss"),
        "seconds": seconds,
        "seconds_per_iteration": seconds / iterations if seconds is not None and iterations else None,
    }


def totals(rows: list[dict]) -> list[dict]:
    """Per training solver, then all together: models, iterations and seconds summed over the rows
    that record them (`timed` says how many do)."""
    groups = sorted({r["solver"] or "?" for r in rows}) + ["all"]
    out = []
    for g in groups:
        members = [r for r in rows if g == "all" or (r["solver"] or "?") == g]
        timed = [r for r in members if r["seconds"] is not None]
        out.append({
            "solver": g, "models": len(members), "timed": len(timed),
            "iterations": sum(r["iterations"] or 0 for r in timed), "seconds": sum(r["seconds"] for r in timed),
        })
    return out


def _cell(v: object, digits: int = 3) -> str:
    if v is None:
        return "–"
    return f"{v:.{digits}f}" if isinstance(v, float) else str(v)


def markdown(rows: list[dict]) -> str:
    lines = [
        "# Training of these models",
        "",
        "From each model's model.json (`training`). Seconds are wall time on the machine that trained it,",
        "summed over resumed runs; models trained side by side shared its cores.",
        "",
        "| model | texture | solver | dt | size | iterations | final loss | seconds | s / iteration |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['model']} | {_cell(r['texture'])} | {_cell(r['solver'])} | {_cell(r['dt'], 2)} | {_cell(r['image_size'])} | "
            f"{_cell(r['iterations'])} | {_cell(r['final_loss'])} | {_cell(r['seconds'], 0)} | {_cell(r['seconds_per_iteration'], 2)} |"
        )
    lines += ["", "| training solver | models | timed | iterations | hours |", "|---|---:|---:|---:|---:|"]
    for t in totals(rows):
        lines.append(f"| {t['solver']} | {t['models']} | {t['timed']} | {t['iterations']} | {t['seconds'] / 3600:.2f} |")
    return "\n".join(lines) + "\n"


def write_training_summary(folders: list[str | Path], out: str | Path) -> list[dict]:
    """training.csv and training.md in OUT; every folder is read before anything is written."""
    rows = [training_row(f) for f in folders]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "training.csv", [{k: r[k] for k in COLUMNS} for r in rows], COLUMNS)
    write_atomic(out / "training.md", markdown(rows))
    return rows
