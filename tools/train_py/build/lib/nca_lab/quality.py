"""Quality check of shipped models: does each one grow its texture? (nca-quality)

Every model is grown from its seeded noise with its own training solver at dt 1 for `horizon`
time units, `runs` runs, and scored with its own texture loss against its own target: the mean
over the last `window` time units, one sample every `loss_every` (nca_lab.eval_runners.run_points;
models of one training solver, grid size and shape run as one batched rollout). Two references
are computed with the same loss and the same feature sampling:

- noise baseline: the model's seed state at t = 0 as an image (to_rgb(seed)) against the target,
  i.e. what the model starts from;
- target vs itself: random size x size crops of the target scored against the target. The loss
  samples 1024 feature vectors per layer, so this is small but not 0 (0 at a 32 px grid, where
  every vector is taken; at grid = training size the "crop" is the whole target, scored with
  other samples); it is the floor no model can beat.

Scale. The target is loaded at the model's training image_size (the pixel scale the model
learned), whatever the grid size: a local rule grows patterns of a fixed pixel size, so a
64 px grid of a 128 px model holds a 64 px piece of the 128 px texture, and it is compared with
the 128 px target (the loss compares feature distributions, so the sizes need not agree), as is
the target-vs-itself crop of the same side.

Criterion. A model *forms its texture* when no run diverged (nca_lab.eval_config's criterion:
a non-finite value or |s| > 10) and its grown loss is below `threshold` (default 0.5) times its
noise baseline; ratio = grown loss / noise baseline. Why 0.5, from measurements (64 px grid):
- the four bundled 128 px models at t = 1000 (docs/results/quality/quality.md): noise baseline
  4.6-5.4, target vs itself 0.7-1.0 (a 64 px crop of the 128 px target), grown 1.0-1.5, ratio
  0.19-0.30; two zoo models half-way through training (500 iterations, 64 px) already reach
  0.18-0.26 (t = 100);
- models that do not form their texture: a zero field stays at its noise, ratio 1.0
  (tests/test_quality.py); the bundled models scored against another texture's target
  (a texture, but the wrong one) give 0.86-1.28 (t = 100).
Half the baseline lies between the two families with a margin of about 1.7x on either side, and
it needs no per-texture constant: the ratio is scale-free because the noise baseline and the
grown loss are measured with the same target features.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import torch
from tqdm import tqdm

from .atomic_file import write_atomic, write_csv
from .checkpoint_import import load_any_model
from .device import resolve_device
from .eval_config import DEFAULT_DIVERGENCE_BOUND, MAX_RUNS, MAX_SIZE, MAX_STEPS, EvalConfig
from .eval_models import model_label, resolve_target, target_size
from .eval_runners import PointResult, run_points
from .images import load_target
from .loss import TextureLoss
from .model import NoiseNCA, to_rgb
from .stack import FIELD_IMPLS, ModelStack
from .tableaux import get_tableau
from .threads import configure_threads
from .vgg import VGGFeatures



@dataclass
class QualityConfig:
    models: list[str] = field(default_factory=list)  # model folders, model.json files or checkpoints
    manifest: str | None = None  # a manifest.json: all its models are checked too (after the ones given)
    textures_dir: str = "data/textures"  # where the target images named in the models' metadata are
    out: str = "docs/results/quality"  # quality.csv, quality.md and contact_sheet.png go here
    horizon: float = 1000.0  # time units grown from the seed (steps = horizon / dt)
    window: float | None = None  # the grown loss averages the last `window` time units (default min(300, horizon))
    loss_every: float = 10.0  # time units between loss samples inside the window
    dt: float = 1.0  # step size (the training solver is each model's own)
    runs: int = 2  # independent runs per model (seeds seed .. seed + runs - 1), batched
    size: int | None = None  # grid side; default each model's training image_size, else 128
    seed: int = 1000  # first seed; the same for every model
    threshold: float = 0.5  # pass: grown loss < threshold x noise baseline and no run diverged
    divergence_bound: float = DEFAULT_DIVERGENCE_BOUND  # |s| above this counts as diverged
    device: str = "auto"  # auto (CUDA when present), cpu or cuda
    field_impl: str = "auto"  # the field's implementation: fast (hand-written, CPU), autograd (GPU), auto
    batch_cells: int = 4_000_000  # models run together until models x runs x size^2 reaches this (memory)
    progress: bool = True


@dataclass
class _Item:
    path: str  # as given (or as found in the manifest)
    label: str
    model: NoiseNCA
    meta: dict
    solver: str  # training solver, the one it is grown with
    size: int  # grid side
    target_path: Path
    target: torch.Tensor  # [1, 3, H, W] at the training scale


def window_of(cfg: QualityConfig) -> float:
    return min(300.0, cfg.horizon) if cfg.window is None else cfg.window


def _check(cfg: QualityConfig) -> None:
    finite_pos = lambda v: v > 0 and math.isfinite(v)  # noqa: E731
    if not finite_pos(cfg.horizon) or not finite_pos(cfg.dt) or not finite_pos(cfg.loss_every):
        raise ValueError(f"horizon, dt and loss_every must be positive, got {cfg.horizon}, {cfg.dt}, {cfg.loss_every}")
    if not 0 < window_of(cfg) <= cfg.horizon:
        raise ValueError(f"need 0 < window <= horizon, got window {cfg.window}, horizon {cfg.horizon}")
    if cfg.horizon / cfg.dt > MAX_STEPS:
        raise ValueError(f"horizon / dt = {cfg.horizon / cfg.dt:g} steps; at most {MAX_STEPS}")
    if not 1 <= cfg.runs <= MAX_RUNS:
        raise ValueError(f"runs must be in [1, {MAX_RUNS}], got {cfg.runs}")
    if cfg.size is not None and not 16 <= cfg.size <= MAX_SIZE:
        raise ValueError(f"size must be in [16, {MAX_SIZE}], got {cfg.size}")
    if not 0 < cfg.threshold <= 1:
        raise ValueError(f"threshold must be in (0, 1], got {cfg.threshold}")
    if not (math.isfinite(cfg.divergence_bound) and cfg.divergence_bound > 0):
        raise ValueError(f"divergence_bound must be a positive finite number, got {cfg.divergence_bound}")
    if cfg.field_impl not in FIELD_IMPLS:
        raise ValueError(f"unknown field implementation {cfg.field_impl!r}; choose one of {', '.join(FIELD_IMPLS)}")
    if cfg.batch_cells < 1:
        raise ValueError(f"batch_cells must be at least 1, got {cfg.batch_cells}")
    if not 0 <= cfg.seed < 2**32 - cfg.runs:
        raise ValueError(f"seed must be in [0, 2^32 - runs), got {cfg.seed}")
    if not Path(cfg.textures_dir).is_dir():
        raise FileNotFoundError(f"textures directory {cfg.textures_dir} does not exist (--textures-dir)")


def manifest_models(manifest: str | Path) -> list[str]:
    """The model.json paths a manifest lists, resolved against the manifest's folder."""
    import json

    p = Path(manifest)
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"manifest {p} does not exist") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"manifest {p} is not valid JSON: {e}") from None
    entries = doc.get("models") if isinstance(doc, dict) else None
    if not isinstance(entries, list) or not all(isinstance(m, dict) and isinstance(m.get("path"), str) for m in entries):
        raise ValueError(f"manifest {p} has no 'models' list of entries with a 'path'")
    return [str(p.parent / m["path"]) for m in entries]


def model_paths(cfg: QualityConfig) -> list[str]:
    paths = list(cfg.models) + (manifest_models(cfg.manifest) if cfg.manifest else [])
    unique = list(dict.fromkeys(paths))  # a model given twice is checked once
    if not unique:
        raise ValueError("no models to check: give model folders or --manifest")
    return unique


def _load(path: str, cfg: QualityConfig, device: torch.device) -> _Item:
    model, meta = load_any_model(path, device=device)
    solver = meta.get("solver") or "euler"
    get_tableau(solver)
    target_path = resolve_target(meta, EvalConfig(textures_dir=cfg.textures_dir), path)
    if not target_path.is_file():
        raise FileNotFoundError(f"{path}: its texture {meta.get('texture')!r} is not in {cfg.textures_dir} (--textures-dir)")
    train_size = target_size(meta)  # also the default grid side
    target = load_target(target_path, train_size).to(device)
    return _Item(path, model_label(path), model.eval(), meta, solver, cfg.size or train_size, target_path, target)


def _groups(items: list[_Item], cfg: QualityConfig) -> list[list[_Item]]:
    """One batched rollout per (training solver, grid size, shape), split at cfg.batch_cells cells."""
    by_key: dict[tuple, list[_Item]] = {}
    for it in items:
        by_key.setdefault((it.solver, it.size, it.model.config.channels, it.model.config.hidden), []).append(it)
    out = []
    for (_, size, _, _), group in by_key.items():
        per = max(1, cfg.batch_cells // (cfg.runs * size * size))
        out += [group[i : i + per] for i in range(0, len(group), per)]
    return out


def target_crops(target: torch.Tensor, side: int, count: int, generator: torch.Generator) -> torch.Tensor:
    """`count` random side x side crops of a [1, 3, H, W] target (the whole of a smaller side)."""
    _, _, h, w = target.shape
    ch, cw = min(side, h), min(side, w)
    ys = torch.randint(0, h - ch + 1, (count,), generator=generator).tolist()
    xs = torch.randint(0, w - cw + 1, (count,), generator=generator).tolist()
    return torch.cat([target[:, :, y : y + ch, x : x + cw] for y, x in zip(ys, xs)])


@torch.no_grad()
def reference_losses(it: _Item, loss_fn: TextureLoss, cfg: QualityConfig) -> tuple[list[float], list[float]]:
    """Per run: (noise baseline, target vs itself), with the loss the grown state is scored by."""
    seeds = it.model.seed(cfg.seed, cfg.runs, it.size, it.size)
    noise = loss_fn(to_rgb(seeds), torch.Generator().manual_seed(cfg.seed))
    gen = torch.Generator().manual_seed(cfg.seed + 1)  # other crops and other feature samples
    self_loss = loss_fn(target_crops(it.target, it.size, cfg.runs, gen), gen)
    return noise.cpu().tolist(), self_loss.cpu().tolist()


def _mean(values: list[float]) -> float:
    live = [v for v in values if not math.isnan(v)]
    return sum(live) / len(live) if live else math.nan


def _row(it: _Item, res: PointResult, noise: list[float], self_loss: list[float], cfg: QualityConfig) -> dict:
    grown, base = _mean(res.scores), _mean(noise)
    diverged = sum(t is not None for t in res.diverged_time)
    ratio = grown / base if not math.isnan(grown) and base > 0 else math.nan
    passed = diverged == 0 and ratio < cfg.threshold
    return {
        "model": it.label,
        "texture": it.target_path.stem,
        "train_solver": it.solver,
        "size": it.size,
        "train_size": it.meta.get("image_size"),
        "iterations": it.meta.get("iterations"),
        "final_loss": it.meta.get("final_loss"),
        "grown_loss": grown,
        "noise_baseline": base,
        "target_self": _mean(self_loss),
        "ratio": ratio,
        "verdict": "pass" if passed else "fail",
        "diverged": diverged > 0,
        "diverged_runs": diverged,
        "runs": cfg.runs,
        "max_abs": max(res.max_abs),
        "path": it.path,
    }


def check_quality(cfg: QualityConfig) -> tuple[list[dict], list[torch.Tensor], list[torch.Tensor]]:
    """Rows (one per model, in input order), grown images (run 0, [3, size, size]) and targets."""
    _check(cfg)
    configure_threads()
    device = resolve_device(cfg.device)
    items = [_load(p, cfg, device) for p in model_paths(cfg)]  # every input is checked before any work
    vgg = VGGFeatures().to(device)
    ecfg = EvalConfig(horizon=cfg.horizon, window=window_of(cfg), loss_every=cfg.loss_every, runs=cfg.runs, seed=cfg.seed, divergence_bound=cfg.divergence_bound, field_impl=cfg.field_impl)
    done: dict[int, tuple[dict, torch.Tensor]] = {}
    index = {id(it): i for i, it in enumerate(items)}
    groups = _groups(items, cfg)
    for group in tqdm(groups, desc="model groups", disable=not cfg.progress):
        loss_fns = [TextureLoss(it.target, it.meta.get("loss") or "ot", vgg=vgg) for it in group]
        ecfg.size = group[0].size
        results = run_points(ModelStack([it.model for it in group], cfg.field_impl), loss_fns, group[0].solver, cfg.dt, ecfg)
        for it, loss_fn, res in zip(group, loss_fns, results):
            noise, self_loss = reference_losses(it, loss_fn, cfg)
            done[index[id(it)]] = (_row(it, res, noise, self_loss, cfg), res.final_rgb)
    rows = [done[i][0] for i in range(len(items))]
    return rows, [done[i][1] for i in range(len(items))], [it.target[0].clamp(0, 1).cpu() for it in items]


COLUMNS = [
    "model", "texture", "train_solver", "size", "train_size", "iterations", "final_loss", "grown_loss",
    "noise_baseline", "target_self", "ratio", "verdict", "diverged", "diverged_runs", "runs", "max_abs", "path",
]  # fmt: skip


def _cell(v: object) -> object:
    return "" if v is None or (isinstance(v, float) and math.isnan(v)) else v


def write_quality_csv(rows: list[dict], path: Path) -> None:
    write_csv(path, [{k: _cell(r[k]) for k in COLUMNS} for r in rows], COLUMNS)


def _fmt(v: object, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return f"{v:.{digits}f}" if isinstance(v, float) else str(v)


def markdown(rows: list[dict], cfg: QualityConfig, seconds: float | None = None) -> str:
    passed = sum(r["verdict"] == "pass" for r in rows)
    lines = [
        "# Model quality check (nca-quality)",
        "",
        f"{len(rows)} models, {passed} pass, {len(rows) - passed} fail. Each grown from its seeded noise with its training solver, "
        f"dt {cfg.dt:g}, {cfg.horizon:g} time units, {cfg.runs} run(s) (seeds from {cfg.seed}); grown loss = its texture loss "
        f"against its target, mean over the last {window_of(cfg):g} time units sampled every {cfg.loss_every:g}.",
        "",
        f"Verdict: **pass** when no run diverged (|s| > {cfg.divergence_bound:g} or non-finite) and "
        f"grown loss < {cfg.threshold:g} x noise baseline (ratio = grown / noise baseline). "
        "Noise baseline: the seed state at t = 0 against the target; target vs itself: random crops of the target "
        "(the floor: the loss samples 1024 feature vectors). Targets at each model's training size; criterion and "
        "scale explained in tools/train_py/nca_lab/quality.py.",
        "",
        "| model | texture | training solver | size | iterations | final training loss | grown loss | noise baseline | target vs itself | ratio | verdict | diverged |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for r in rows:
        div = f"yes ({r['diverged_runs']}/{r['runs']})" if r["diverged"] else "no"
        size = f"{r['size']}" + (f" (trained {r['train_size']})" if r["train_size"] not in (None, r["size"]) else "")
        lines.append(
            f"| {r['model']} | {r['texture']} | {r['train_solver']} | {size} | {_fmt(r['iterations'])} | {_fmt(r['final_loss'])} | "
            f"{_fmt(r['grown_loss'])} | {_fmt(r['noise_baseline'])} | {_fmt(r['target_self'])} | {_fmt(r['ratio'], 2)} | "
            f"{'**pass**' if r['verdict'] == 'pass' else 'FAIL'} | {div} |"
        )
    lines += ["", "![targets and grown textures](contact_sheet.png)", ""]
    if seconds is not None:
        lines += [f"Wall time {seconds:.0f} s.", ""]
    return "\n".join(lines)


def contact_sheet(rows: list[dict], grown: list[torch.Tensor], targets: list[torch.Tensor], path: Path, tile: int = 128, columns: int = 4) -> None:
    """One PNG: per model its target and its grown texture (run 0) at one scale (a 64 px grid of a
    128 px model fills half its tile), with the model's id, grown loss, noise baseline and verdict."""
    import numpy as np
    from PIL import Image, ImageDraw, ImageFont

    def image(rgb: torch.Tensor, scale: float) -> Image.Image:
        arr = (rgb.clamp(0, 1).permute(1, 2, 0).numpy() * 255 + 0.5).astype(np.uint8)
        im = Image.fromarray(arr)
        resample = Image.NEAREST if scale > 1 else Image.LANCZOS
        return im.resize((max(1, round(im.size[0] * scale)), max(1, round(im.size[1] * scale))), resample)

    font = ImageFont.load_default(size=12)
    pad, label_h = 6, 34
    cell_w, cell_h = 2 * tile + 3 * pad, tile + label_h + pad
    cols = max(1, min(columns, len(rows)))
    n_rows = math.ceil(len(rows) / cols)
    sheet = Image.new("RGB", (cols * cell_w, n_rows * cell_h + pad), "white")
    draw = ImageDraw.Draw(sheet)
    for i, (r, g, t) in enumerate(zip(rows, grown, targets)):
        x0, y0 = (i % cols) * cell_w + pad, (i // cols) * cell_h + pad
        scale = tile / max(*t.shape[-2:], *g.shape[-2:])  # one scale for both: the pixel sizes compare
        sheet.paste(image(t, scale), (x0, y0))
        sheet.paste(image(g, scale), (x0 + tile + pad, y0))
        verdict = "diverged" if r["diverged"] else r["verdict"]
        colour = (0, 110, 0) if r["verdict"] == "pass" else (180, 0, 0)
        draw.text((x0, y0 + tile + 3), r["model"], fill="black", font=font)
        draw.text((x0, y0 + tile + 17), f"target | grown {_fmt(r['grown_loss'], 2)} (noise {_fmt(r['noise_baseline'], 2)}) {verdict}", fill=colour, font=font)
    write_atomic(path, lambda f: sheet.save(f, format="PNG", optimize=True))


def run_quality(cfg: QualityConfig) -> list[dict]:
    """check_quality, then quality.csv, quality.md and contact_sheet.png in cfg.out."""
    start = time.perf_counter()
    rows, grown, targets = check_quality(cfg)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    write_quality_csv(rows, out / "quality.csv")
    contact_sheet(rows, grown, targets, out / "contact_sheet.png")
    write_atomic(out / "quality.md", markdown(rows, cfg, time.perf_counter() - start))
    return rows


__all__ = ["QualityConfig", "check_quality", "contact_sheet", "manifest_models", "markdown", "reference_losses", "run_quality", "target_crops"]
