"""The study's jobs: training a group of models with one training solver, and evaluating a chunk
of models. Each is a small picklable object run by job_runner.run_jobs (here, in local worker
processes or on a Dask cluster), and each is idempotent: a finished job's output is reused.

Keys: a trained model's folder records the inputs it was trained from (inputs.json: every
training setting but the ones a resume may change); a folder holding another model's inputs is
an error, never silently reused. Evaluation results are keyed by the model's weights and every
setting that affects them (eval_cache.py).
"""

from __future__ import annotations

import json
from contextlib import ExitStack
from dataclasses import asdict, dataclass
from pathlib import Path

from .atomic_file import write_atomic
from .checkpoint_format import checkpoint_path
from .eval_config import EvalConfig
from .evaluate import evaluate_models
from .output_lock import exclusive_output
from .train import train_many
from .train_config import RESUME_FREE, TrainConfig, settings_changed


def training_inputs(cfg: TrainConfig) -> dict:
    return json.loads(json.dumps({k: v for k, v in asdict(cfg).items() if k not in RESUME_FREE}))


def _same_inputs(recorded: object, wanted: dict) -> bool:
    """The inputs a model folder records against a job's (its texture may have moved: train_config.settings_changed)."""
    return isinstance(recorded, dict) and not settings_changed(recorded, wanted)


@dataclass
class TrainJob:
    """K textures with one training solver, trained as one batched computation (train_many)."""

    cfgs: list[TrainConfig]

    def run(self) -> list[str]:
        """The models' export folders; trains (or resumes) only the unfinished ones.

        Each model folder is locked while its job runs: a job rerun elsewhere while the first is
        still alive (its scheduler went away, not its worker) refuses instead of writing into
        the same checkpoint. A model is finished once its model.json exists, which the export
        writes last (model_format.py), so a job killed during the export trains again."""
        with ExitStack() as locks:
            todo, resume = [], []
            for cfg in self.cfgs:
                run_dir = Path(cfg.out_dir)
                locks.enter_context(exclusive_output(run_dir, "the model folder"))
                record = run_dir / "inputs.json"
                if record.exists() and not _same_inputs(json.loads(record.read_text()), training_inputs(cfg)):
                    raise ValueError(f"{run_dir} holds a model trained with other settings (see its inputs.json); choose another --out or remove it")
                if not (run_dir / "export" / "model.json").exists():
                    write_atomic(record, json.dumps(training_inputs(cfg), indent=1))
                    todo.append(cfg)
                    resume.append(checkpoint_path(run_dir).exists())
            if todo:
                train_many(todo, resume)
        return [str(Path(c.out_dir) / "export") for c in self.cfgs]


@dataclass
class EvalJob:
    """A chunk of models x every test solver and dt (evaluate_models: one batched rollout per point)."""

    cfg: EvalConfig

    def run(self) -> list[dict]:
        return evaluate_models(self.cfg)
