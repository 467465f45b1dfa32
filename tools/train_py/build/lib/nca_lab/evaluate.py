"""Evaluation (docs/method.md section 3): every model x test solver x dt, N runs from fresh
seeds, the loss averaged over the final window; the orchestration of the pieces below.

eval_config.py holds the settings and the divergence criterion, eval_runners.py the batched
runs of one point, eval_models.py how a model is named and scored, eval_cache.py the results
cache, eval_results.py the result files.
"""

from __future__ import annotations

import json
from pathlib import Path

from tqdm import tqdm

from .checkpoint_import import load_any_model
from .device import resolve_device
from .eval_cache import cache_key, cache_settings, cached_rows, discard_stale_saves, save_rows
from .eval_config import EvalConfig, check_config, eval_points
from .eval_models import EvalModel, model_label, resolve_target, target_size
from .eval_results import point_rows, write_results
from .eval_runners import run_points
from .images import load_target, save_rgb
from .loss import TextureLoss
from .model import check_finite_weights
from .solvers import StepSizeTooSmall
from .stack import ModelStack
from .threads import configure_threads
from .vgg import VGGFeatures

# codegen.py and fixtures.py read the bound from here.
__all__ = ["EvalConfig", "evaluate", "evaluate_models"]


def evaluate_models(cfg: EvalConfig) -> list[dict]:
    """Rows, one per (model, test solver, dt, run), and the per-model results and images in cfg.out;
    resumable: a model whose results exist for the same weights and settings is read back.

    The models still to evaluate run together, in batches of cfg.batch_cells cells: one
    batched rollout per (test solver, dt) for all of them (run_points)."""
    check_config(cfg)
    configure_threads()
    device = resolve_device(cfg.device)
    out = Path(cfg.out)
    (out / "partial").mkdir(parents=True, exist_ok=True)
    settings = json.loads(json.dumps(cache_settings(cfg, device)))
    done: dict[str, list[dict]] = {}
    todo: list[EvalModel] = []
    for model_path in cfg.models:
        label = model_label(model_path)
        partial = out / "partial" / f"{label}.json"
        model, meta = load_any_model(model_path, cfg.noise_level, solver=cfg.train_solver, solver_pattern=cfg.solver_pattern, device=device)
        check_finite_weights(model, model_path)  # load_any_model refuses them too; a result must never depend on that
        target = resolve_target(meta, cfg, model_path)
        key = cache_key(model, meta, target)
        cached = cached_rows(partial, settings, key, len(eval_points(cfg)) * cfg.runs)
        if cached is not None:
            done[model_path] = cached
        else:
            discard_stale_saves(partial)
            todo.append(EvalModel(model_path, label, model.eval(), meta, target, partial, key))
    vgg = VGGFeatures().to(device) if todo else None
    points = eval_points(cfg)
    for batch in _batches(todo, cfg):
        loss_fns = [TextureLoss(load_target(it.target_path, target_size(it.meta)).to(device), it.meta.get("loss") or "ot", vgg=vgg) for it in batch]
        stack = ModelStack([it.model for it in batch], cfg.field_impl)
        batch_rows: list[list[dict]] = [[] for _ in batch]
        desc = batch[0].label if len(batch) == 1 else f"{len(batch)} models"
        for solver, dt in tqdm(points, desc=desc, disable=not cfg.progress):
            try:
                results = run_points(stack, loss_fns, solver, dt, cfg)
            except StepSizeTooSmall as e:
                raise ValueError(f"{', '.join(it.label for it in batch)}: {e}") from None
            for it, res, model_rows in zip(batch, results, batch_rows):
                save_rgb(res.final_rgb, out / "images" / (f"{it.label}__{solver}.png" if dt is None else f"{it.label}__{solver}__dt{dt:g}.png"))
                model_rows += point_rows(it, solver, dt, res, cfg)
        for it, model_rows in zip(batch, batch_rows):
            save_rows(it.partial, settings, it.key, model_rows)
            done[it.path] = model_rows
    return [row for p in cfg.models for row in done[p]]


def evaluate(cfg: EvalConfig) -> list[dict]:
    """evaluate_models, then results.csv and results.json in cfg.out."""
    rows = evaluate_models(cfg)
    write_results(rows, Path(cfg.out))
    return rows


def _batches(items: list[EvalModel], cfg: EvalConfig) -> list[list[EvalModel]]:
    """Models of one shape, at most cfg.batch_cells cells (models x runs x size^2) per batch."""
    per_batch = max(1, cfg.batch_cells // (cfg.runs * cfg.size * cfg.size))
    by_shape: dict[tuple[int, int], list[EvalModel]] = {}
    for it in items:
        by_shape.setdefault((it.model.config.channels, it.model.config.hidden), []).append(it)
    return [group[i : i + per_batch] for group in by_shape.values() for i in range(0, len(group), per_batch)]
