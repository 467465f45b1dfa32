"""The evaluation's results: one row per (model, test solver, dt, run), written as results.json
and results.csv, and read back from either (the committed results under docs/ keep only the CSV)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from .atomic_file import write_atomic, write_csv
from .eval_config import EvalConfig
from .eval_models import EvalModel
from .eval_runners import PointResult


RESULT_COLUMNS = ["model", "texture", "train_solver", "train_dt", "test_solver", "dt", "run", "seed", "steps", "diverged", "diverged_time", "score", "max_abs"]
# The rows of adaptive solvers also carry these (dt is None there; steps counts the accepted steps);
# results.csv has these columns only when some row does.
ADAPTIVE_COLUMNS = ["rtol", "atol", "rejected_steps", "dt_median", "dt_min", "dt_max"]


def write_results(rows: list[dict], out: Path) -> None:
    """results.json (every row as is) and results.csv (empty cells for None) in `out`."""
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "results.json", json.dumps(rows, indent=0))
    columns = RESULT_COLUMNS + (ADAPTIVE_COLUMNS if any("dt_median" in r for r in rows) else [])
    write_csv(out / "results.csv", [{k: r.get(k) for k in columns} for r in rows], columns)


# How results.csv's text reads back into results.json's values (an empty cell is None).
_CSV_INTS = {"run", "seed", "steps", "rejected_steps"}
_CSV_FLOATS = {"train_dt", "dt", "diverged_time", "score", "max_abs", "rtol", "atol", "dt_median", "dt_min", "dt_max"}


def _csv_value(column: str, text: str):
    if text == "":
        return None
    if column == "diverged":
        if text not in ("True", "False"):
            raise ValueError(f"diverged is {text!r}, not True or False")
        return text == "True"
    if column in _CSV_INTS:
        return int(text)
    if column in _CSV_FLOATS:
        return float(text)
    return text


def _read_results_csv(p: Path) -> list[dict]:
    """results.csv's rows as results.json has them: the committed results under docs/ keep only the CSV."""
    with open(p, newline="") as f:
        reader = csv.DictReader(f)
        if not set(RESULT_COLUMNS) <= set(reader.fieldnames or []):
            raise ValueError(f"{p} is not an nca-eval results file: its header lacks {sorted(set(RESULT_COLUMNS) - set(reader.fieldnames or []))}")
        try:
            # A fixed-step row has no adaptive columns in results.json; results.csv leaves them empty.
            return [{k: _csv_value(k, v) for k, v in row.items() if not (k in ADAPTIVE_COLUMNS and v == "")} for row in reader]
        except (ValueError, TypeError) as e:
            raise ValueError(f"{p} is not an nca-eval results file: line {reader.line_num}: {e}") from None


def read_results(path: str | Path) -> list[dict]:
    """nca-eval's rows from its output folder (results.json), its results.json or its results.csv."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.json"
    try:
        if p.suffix == ".csv":
            return _read_results_csv(p)
        rows = json.loads(p.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"no evaluation results at {p}; run nca-eval first") from None
    except (json.JSONDecodeError, UnicodeDecodeError, IsADirectoryError) as e:
        raise ValueError(f"{p} is not an nca-eval results file: {e}") from None
    if not isinstance(rows, list) or (rows and not set(RESULT_COLUMNS) <= set(rows[0])):
        raise ValueError(f"{p} is not an nca-eval results file")
    return rows


def point_rows(it: EvalModel, solver: str, dt: float | None, res: PointResult, cfg: EvalConfig) -> list[dict]:
    """One row per run; an adaptive solver (dt None) counts accepted steps and adds its step-size record."""
    if dt is None:
        extras = [
            {"steps": st["accepted"], "rtol": cfg.rtol, "atol": cfg.atol, "rejected_steps": st["rejected"],
             "dt_median": st["dt_median"], "dt_min": st["dt_min"], "dt_max": st["dt_max"]}
            for st in res.steps or []
        ]  # fmt: skip
    else:
        extras = [{"steps": max(1, round(cfg.horizon / dt))} for _ in range(cfg.runs)]
    return [
        {
            "model": it.label,
            "texture": it.target_path.stem,
            "train_solver": it.meta.get("solver"),
            "train_dt": it.meta.get("dt"),
            "test_solver": solver,
            "dt": dt,
            "run": r,
            "seed": cfg.seed + r,
            "steps": extra["steps"],
            "diverged": res.diverged_time[r] is not None,
            "diverged_time": res.diverged_time[r],
            "score": None if math.isnan(res.scores[r]) else res.scores[r],
            "max_abs": res.max_abs[r],
            **{k: v for k, v in extra.items() if k != "steps"},
        }
        for r, extra in enumerate(extras)
    ]
