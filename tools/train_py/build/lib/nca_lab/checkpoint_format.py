"""A training run's files on disk: checkpoint.pt and the pool of states beside it.

checkpoint.pt carries the config, the model, the optimiser, the scheduler, the loss history and
every RNG state (small enough to commit); the pool (pool-<iteration>.pt, 200 MB at paper scale,
named by the checkpoint) lies beside it. Both are plain dicts of tensors, lists and numbers, so
they load with weights_only=True and no class of this package is pickled in them.

The two files are one atomic unit, safe against a kill at any instant: each is written to a
temporary file, flushed and renamed into place; the new pool goes in under a new name first,
then the checkpoint that names it replaces the old checkpoint (the commit point), and only
then is the previous pool deleted. Until that rename the old checkpoint and the pool it names
are untouched; after it the new pair is complete. Leftovers of an interrupted save (temporary
files, a pool no checkpoint names) are removed by the next save or resume.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import torch

from .atomic_file import write_atomic
from .run_events import events
from .safe_load import load_checkpoint
from .train_config import TrainConfig

# What a training checkpoint holds ("exact_resume" and "pool" are optional: older ones lack them);
# reading its model (nca-eval, nca-export) needs only the first four.
CHECKPOINT_KEYS = ("config", "model", "texture_losses", "seconds", "iteration", "optimizer", "scheduler", "fresh_seed", "losses", "rng")
MODEL_KEYS = CHECKPOINT_KEYS[:4]

LEGACY_POOL = "pool.pt"  # the pool's name before pools were tagged (checkpoints without a "pool" entry)
_POOL_NAME = re.compile(r"pool(-\d+)?\.pt")  # the pool names a checkpoint may refer to: no paths
_STALE = re.compile(r"(\.(checkpoint\.pt|pool-\d+\.pt)\.\d+\.tmp|checkpoint\.tmp|pool\.tmp)")  # ours, current and old


def checkpoint_path(out_dir: Path) -> Path:
    return out_dir / "checkpoint.pt"


def pool_name(iteration: int) -> str:
    return f"pool-{iteration:08d}.pt"


def pool_path(out_dir: Path, name: str = LEGACY_POOL) -> Path:
    return out_dir / name


def is_pool_name(name: object) -> bool:
    return isinstance(name, str) and _POOL_NAME.fullmatch(name) is not None


def read_training_checkpoint(state: object, path: Path, keys: tuple[str, ...] = CHECKPOINT_KEYS) -> TrainConfig:
    """The config of a loaded training checkpoint, after checking that it has the entries `keys`
    (all of them for a resume); one-line errors (ValueError) name the file and what is wrong."""
    if not isinstance(state, dict):
        raise ValueError(f"{path} holds a {type(state).__name__}, not an nca-train checkpoint")
    missing = [k for k in keys if k not in state]
    if missing:
        raise ValueError(f"{path} is not a complete nca-train checkpoint: it lacks {', '.join(missing)}")
    for key in ("iteration", "fresh_seed"):
        if key in state and (isinstance(state[key], bool) or not isinstance(state[key], int) or state[key] < 0):
            raise ValueError(f"{path}: {key} must be a non-negative integer, got {state[key]!r}")
    for key in ("losses", "texture_losses"):
        if key in state and not (isinstance(state[key], list) and len(state[key]) == state.get("iteration", len(state[key]))):
            raise ValueError(f"{path}: {key} must be a list of one loss per iteration")
    if isinstance(state["seconds"], bool) or not isinstance(state["seconds"], (int, float)):
        raise ValueError(f"{path}: seconds must be a number, got {state['seconds']!r}")
    try:
        return TrainConfig.from_dict(state["config"])
    except (TypeError, ValueError) as e:
        raise ValueError(f"{path}: {e}") from None


def read_pool(path: Path, iteration: int, shape: tuple[int, ...], device: torch.device) -> torch.Tensor | None:
    """The pool saved with the checkpoint of `iteration`, or None (with a warning) where it cannot be used."""
    why = "is missing"
    if path.exists():
        try:
            saved = load_checkpoint(path, device)
        except ValueError as e:
            saved, why = None, f"is unreadable ({e})"
        if isinstance(saved, dict) and saved.get("iteration") != iteration:
            why = "is from another iteration"
        elif isinstance(saved, dict) and isinstance(saved.get("pool"), torch.Tensor) and tuple(saved["pool"].shape) == shape:
            return saved["pool"]
        elif saved is not None:
            why = f"does not hold a pool of shape {list(shape)}"
    warnings.warn(f"--resume: {path} {why}; continuing from a fresh pool (not bit-exact)")
    return None


def save_checkpoint(out_dir: Path, iteration: int, pool: torch.Tensor, state: dict) -> None:
    """Commit the pair of `iteration`: the new pool under a new name, then the checkpoint `state`
    naming it (the commit point), then the old pool goes. A kill at any point leaves one complete
    checkpoint-and-pool pair."""
    name = pool_name(iteration)
    pool_state = {"iteration": iteration, "pool": pool}
    write_atomic(pool_path(out_dir, name), lambda f: torch.save(pool_state, f), f"pool@{iteration}")
    # The pool file saved with this checkpoint (not part of it: pools are large).
    checkpoint = {**state, "pool": name}
    write_atomic(checkpoint_path(out_dir), lambda f: torch.save(checkpoint, f), f"checkpoint@{iteration}")
    remove_leftovers(out_dir, name)
    events().reached(f"cleaned@{iteration}")


def remove_leftovers(out_dir: Path, keep_pool: str | None) -> None:
    """Temporary files of interrupted saves, and every pool but the one the checkpoint names."""
    for p in out_dir.iterdir():
        if _STALE.fullmatch(p.name) or (_POOL_NAME.fullmatch(p.name) and p.name != keep_pool):
            p.unlink(missing_ok=True)
