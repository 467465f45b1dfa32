"""Loading models from any of the files people have: our model folders / model.json, our training
checkpoints, Noise-NCA state dicts (w1.weight, w1.bias, w2.weight and, in the official
weights.pt files, a one-element noise_level) and the seed paper notebook's whole-module files.

No file's code ever runs: .pt files go through safe_load (torch.load with weights_only=True)
or, for whole-module files, pickled_module's restricted unpickler. Imported files do not record
how they were trained, so their training solver comes from a flag, a file-name pattern, or
defaults to euler with ``solver_source: "default"`` in the metadata (docs/model-format.md).
"""

from __future__ import annotations

import math
import re
import string
from pathlib import Path

import torch

from .checkpoint_format import MODEL_KEYS, read_training_checkpoint
from .model import FEATURES_PER_CHANNEL, NCAConfig, NoiseNCA, check_finite_weights
from .model_format import ModelFormatError, load_model_file
from .pickled_module import NOTEBOOK_CLASS, read_pickled_module
from .safe_load import CheckpointError, UnsafeCheckpointError, load_checkpoint, map_device
from .tableaux import TABLEAUX
from .train_outputs import training_metadata

REQUIRED_KEYS = ("w1.weight", "w1.bias", "w2.weight")

# Placeholders of a --solver-pattern. {solver} stops at "_" and "-" so "{solver}_{index}" splits.
_FIELD_REGEX = {"solver": r"[A-Za-z0-9]+", "index": r"\d+"}
_OTHER_FIELD = r".+?"


def _pattern_regex(pattern: str) -> re.Pattern:
    parts, seen = [], set()
    try:
        parsed = list(string.Formatter().parse(pattern))
    except ValueError as e:
        raise CheckpointError(f"bad --solver-pattern {pattern!r}: {e}") from None
    for literal, field, spec, conversion in parsed:
        parts.append(re.escape(literal))
        if field is None:
            continue
        if not field.isidentifier() or spec or conversion or field in seen:
            raise CheckpointError(f"bad --solver-pattern {pattern!r}: placeholders are plain distinct names like {{solver}} and {{index}}")
        seen.add(field)
        parts.append(f"(?P<{field}>{_FIELD_REGEX.get(field, _OTHER_FIELD)})")
    if "solver" not in seen:
        raise CheckpointError(f"bad --solver-pattern {pattern!r}: it must contain {{solver}}")
    return re.compile("".join(parts))


def solver_from_name(pattern: str, stem: str) -> str:
    """The training solver named by a file stem under a pattern: ("{solver}_{index}", "rk4_3") -> "rk4"."""
    m = _pattern_regex(pattern).fullmatch(stem)
    if m is None:
        raise CheckpointError(f"file name {stem!r} does not match --solver-pattern {pattern!r}")
    name = m.group("solver")
    if name not in TABLEAUX:
        raise CheckpointError(f"file name {stem!r} names solver {name!r} (by --solver-pattern {pattern!r}), which is unknown; choose one of {', '.join(TABLEAUX)}")
    return name


def model_from_state_dict(state: dict, noise_level: float) -> NoiseNCA:
    """A NoiseNCA from a Noise-NCA state dict; channels and hidden size are read off the shapes."""
    missing = [k for k in REQUIRED_KEYS if k not in state]
    if missing:
        raise CheckpointError(f"checkpoint lacks {', '.join(missing)} (has {', '.join(sorted(state)[:8])})")
    w1, b1, w2 = (torch.as_tensor(state[k]).detach().float().cpu() for k in REQUIRED_KEYS)
    if w1.dim() == 2:  # accept Linear-shaped weights too
        w1 = w1[:, :, None, None]
    if w2.dim() == 2:
        w2 = w2[:, :, None, None]
    hidden, features = w1.shape[:2]
    channels = w2.shape[0]
    if w1.shape[2:] != (1, 1) or w2.shape[2:] != (1, 1):
        raise CheckpointError(f"w1.weight and w2.weight must be 1x1 convolutions, got {tuple(w1.shape)} and {tuple(w2.shape)}")
    if features != FEATURES_PER_CHANNEL * channels or w2.shape[1] != hidden or b1.shape != (hidden,):
        raise CheckpointError(
            f"inconsistent shapes: w1.weight {tuple(w1.shape)}, w1.bias {tuple(b1.shape)}, w2.weight {tuple(w2.shape)}; "
            f"expected [hidden, 4*channels], [hidden], [channels, hidden]"
        )
    if not all(torch.isfinite(t).all() for t in (w1, b1, w2)):
        raise CheckpointError("checkpoint weights contain non-finite values")
    try:
        model = NoiseNCA(NCAConfig(channels, hidden, noise_level))
    except ValueError as e:
        raise CheckpointError(f"the checkpoint's model is outside the model limits: {e}") from None
    model.load_state_dict({"w1.weight": w1, "w1.bias": b1, "w2.weight": w2})
    return model


def _recorded_noise_level(state: dict, p: Path) -> float | None:
    """The noise_level an official weights.pt carries (a one-element tensor), if any."""
    value = state.get("noise_level")
    if value is None:
        return None
    t = torch.as_tensor(value)
    if t.numel() != 1 or not math.isfinite(level := float(t.reshape(()))) or not 0 < level <= 100:
        raise CheckpointError(f"{p}: noise_level must be one finite number in (0, 100], got {t.tolist()}")
    return level


def _import_solver(stem: str, solver: str | None, solver_pattern: str | None) -> tuple[str, str]:
    """(solver, where it came from) for a file that does not record its training solver."""
    if solver is not None:
        if solver not in TABLEAUX:
            raise CheckpointError(f"unknown solver {solver!r}; choose one of {', '.join(TABLEAUX)}")
        return solver, "flag"
    if solver_pattern is not None:
        return solver_from_name(solver_pattern, stem), "file name"
    return "euler", "default"


def _read_pt(p: Path, device: torch.device) -> tuple[object, str]:
    """(the loaded object, which format it was): the weights-only load first; files it refuses for
    naming the notebook's class go to the restricted unpickler, which refuses anything else."""
    try:
        return load_checkpoint(p, device), "state dict"
    except UnsafeCheckpointError as e:
        if NOTEBOOK_CLASS not in e.refused:
            raise
    return read_pickled_module(p, device), "whole module"


def _recorded_solver(meta: dict, solver: str | None, solver_pattern: str | None, p: Path) -> dict:
    """The metadata of a file that records its training solver, which it keeps: a flag saying
    otherwise would mislabel the model. An import exported unlabelled (solver_source "default")
    records none, so the flag or pattern (against the folder's name) labels it now."""
    if meta.get("solver_source") == "default":
        folder = p.parent if p.suffix == ".json" else p
        train_solver, source = _import_solver(folder.name, solver, solver_pattern)
        return {**meta, "solver": train_solver, "solver_source": source}
    recorded = meta.get("solver")
    if solver is not None and recorded is not None and solver != recorded:
        raise CheckpointError(f"{p} records training solver {recorded!r}; --solver {solver!r} contradicts it")
    return meta


def load_any_model(
    path: str | Path, noise_level: float | None = None, *, solver: str | None = None, solver_pattern: str | None = None, device: str | torch.device = "cpu"
) -> tuple[NoiseNCA, dict]:
    """(model on `device`, training metadata) from a model folder, model.json, our checkpoint.pt, a
    Noise-NCA state dict or a whole-module file.

    noise_level overrides the one an official weights.pt carries and is required for state dicts
    without one. solver / solver_pattern give an imported file's training solver; files that
    record theirs keep it, and a `solver` that contradicts it is an error.
    """
    model, meta = _load_any_model(Path(path), noise_level, solver, solver_pattern, map_device(device))
    try:
        check_finite_weights(model, str(path))  # every format: a broken model must not pass for a diverging one
    except ValueError as e:
        raise CheckpointError(str(e)) from None
    return model, meta


def _from_training_checkpoint(raw: dict, p: Path) -> tuple[NoiseNCA, dict]:
    cfg = read_training_checkpoint(raw, p, MODEL_KEYS)
    try:
        model = NoiseNCA(NCAConfig(cfg.channels, cfg.hidden, cfg.noise_level))
    except ValueError as e:
        raise CheckpointError(f"{p}: its config is outside the model limits: {e}") from None
    load_weights(model, raw["model"], p)
    meta = training_metadata(cfg, raw["texture_losses"], raw["seconds"], raw.get("exact_resume", True))
    return model, meta


def load_weights(model: NoiseNCA, state: object, p: Path) -> None:
    """Load a state dict, with a one-line error naming the file for wrong keys or shapes."""
    want = {k: tuple(v.shape) for k, v in model.state_dict().items()}
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise CheckpointError(f"{p}: its model entry is not a state dict of tensors")
    if set(state) != set(want):
        raise CheckpointError(f"{p}: its model holds {', '.join(sorted(map(str, state)))}; expected {', '.join(sorted(want))}")
    wrong = [f"{k} is {list(state[k].shape)}, not {list(shape)}" for k, shape in want.items() if tuple(state[k].shape) != shape]
    if wrong:
        raise CheckpointError(f"{p}: weights do not fit the model its config describes: {'; '.join(wrong)}")
    model.load_state_dict(state)


def _load_any_model(p: Path, noise_level: float | None, solver: str | None, solver_pattern: str | None, dev: torch.device) -> tuple[NoiseNCA, dict]:
    if p.is_dir() or p.suffix == ".json":
        model, meta = load_model_file(p)
        return model.to(dev), _recorded_solver(meta, solver, solver_pattern, p)
    if not p.is_file():
        raise CheckpointError(f"model path {p} does not exist")
    raw, fmt = _read_pt(p, dev)
    if isinstance(raw, dict) and "config" in raw and "model" in raw:  # our training checkpoint
        model, meta = _from_training_checkpoint(raw, p)
        return model.to(dev), _recorded_solver(meta, solver, solver_pattern, p)
    if isinstance(raw, dict) and isinstance(raw.get("state_dict"), dict):
        raw = raw["state_dict"]
    if not isinstance(raw, dict):
        raise CheckpointError(f"{p} holds a {type(raw).__name__}, not a state dict")
    level = noise_level if noise_level is not None else _recorded_noise_level(raw, p)
    if level is None:
        raise CheckpointError(f"{p} is a Noise-NCA checkpoint without a noise_level entry: pass --noise-level")
    try:
        model = model_from_state_dict(raw, level)
    except CheckpointError as e:
        raise CheckpointError(f"{p}: {e}") from None
    train_solver, source = _import_solver(p.stem, solver, solver_pattern)
    meta = {
        "source": "import",
        "format": fmt,
        "texture": None,
        "solver": train_solver,
        "solver_source": source,  # flag, file name, or default (an unlabelled import)
        "dt": 1.0,
        "iterations": None,
        "final_loss": None,
        "checkpoint": p.name,
    }
    return model.to(dev), meta


__all__ = ["CheckpointError", "ModelFormatError", "load_any_model", "model_from_state_dict", "solver_from_name"]
