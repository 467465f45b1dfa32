"""The evaluation's cache of results: one partial file per model, keyed by a digest of its weights,
its target's content and every setting that can change a result (never its folder name), so a
rerun, or another study that evaluates the same model, reads finished results back."""

from __future__ import annotations

import hashlib
import json
import warnings
from dataclasses import asdict
from pathlib import Path

import torch

from .atomic_file import temporaries_of, write_atomic
from .eval_config import EvalConfig
from .eval_models import target_size
from .eval_results import RESULT_COLUMNS
from .model import NoiseNCA
from .tableaux import is_adaptive


ADAPTIVE_SETTINGS = ("rtol", "atol", "dt_min", "dt_max")
# Where the targets are, not what they are: the key holds each target's SHA-256. Caches saved
# before it was left out still carry it, and match without it.
LOCATION_SETTINGS = ("textures_dir",)


def cache_settings(cfg: EvalConfig, device: torch.device) -> dict:
    """Every setting that can change a result (the batching and the field's implementation cannot).
    The adaptive solvers' settings count only where an adaptive solver is evaluated, so the cached
    results of fixed-step evaluations stay valid."""
    skip = ("models", "out", "progress", "batch_cells", "field_impl", "device", *LOCATION_SETTINGS)
    if not any(is_adaptive(s) for s in cfg.solvers):
        skip += ADAPTIVE_SETTINGS
    return {**{k: v for k, v in asdict(cfg).items() if k not in skip}, "device": device.type}


def weights_digest(model: NoiseNCA) -> str:
    """SHA-256 of the model's weights and seed noise level: what the cache of results is keyed by,
    with the settings (a folder name says nothing about what is inside it)."""
    h = hashlib.sha256(json.dumps(model.config.to_dict(), sort_keys=True).encode())
    for name, t in sorted(model.state_dict().items()):
        h.update(name.encode())
        h.update(t.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


def _file_digest(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None  # a missing target: loading it (when the model is evaluated) says so


def cache_key(model: NoiseNCA, meta: dict, target_path: Path) -> dict:
    """What a model's results depend on besides the settings: its weights, its target image's
    content, its loss, and the training labels its rows carry (never its folder name)."""
    return {
        "weights": weights_digest(model),
        "target": target_path.name,
        "target_sha256": _file_digest(target_path),
        "target_size": target_size(meta),
        "loss": meta.get("loss") or "ot",
        "train_solver": meta.get("solver"),
        "train_dt": meta.get("dt"),
    }


def cached_rows(partial: Path, settings: dict, key: dict, expected_rows: int) -> list[dict] | None:
    """The rows saved for the same model and settings, or None. A partial that cannot be read is
    named in a warning, discarded and recomputed (it is replaced when the model is done)."""
    if not partial.exists():
        return None
    try:
        saved = json.loads(partial.read_text())
        where_free = {k: v for k, v in saved["settings"].items() if k not in LOCATION_SETTINGS}
        same = where_free == settings and saved.get("key") == key
        rows = saved["rows"]
        if same and not (isinstance(rows, list) and len(rows) == expected_rows and all(isinstance(r, dict) and set(RESULT_COLUMNS) <= set(r) for r in rows)):
            raise ValueError(f"it holds {len(rows) if isinstance(rows, list) else 'no'} result rows, not {expected_rows}")
    except (ValueError, KeyError, TypeError, AttributeError, OSError) as e:  # ValueError: bad JSON, bad UTF-8, bad rows
        warnings.warn(f"{partial} is unreadable ({type(e).__name__}: {e}); discarding it and evaluating again")
        return None
    return rows if same else None


def discard_stale_saves(partial: Path) -> None:
    """Remove the temporary files a killed evaluation left while saving this model's results
    (write_atomic's .NAME.PID.tmp). They are never read as results; this only tidies. Only one
    job evaluates a model at a time (the output folder is locked, and a study's evaluation jobs
    get disjoint models), so none of them is live."""
    for p in temporaries_of(partial):
        p.unlink(missing_ok=True)


def save_rows(partial: Path, settings: dict, key: dict, rows: list[dict]) -> None:
    """A model's finished rows, for cached_rows to read back on a rerun."""
    write_atomic(partial, json.dumps({"settings": settings, "key": key, "rows": rows}), event="eval-partial")
