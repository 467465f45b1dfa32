"""Crash-safe resume: a training process SIGKILLed at any point, inside the checkpoint write
included, resumes to exactly the run that was never interrupted, and leaves no stray files.

The kills are real: each run is a `nca-train` subprocess. It installs pause_hook's hook for one
of the run's events (nca_lab/run_events.py), which makes the process announce that event on
stderr and wait there; the test then sends SIGKILL. Events: step@N (iteration N computed, not
applied), finish@N, and for the two files of the save at iteration N, pool@N-... and
checkpoint@N-... with -partial (the temporary file half written), -written (complete, not
renamed) and -renamed; cleaned@N (the old pool deleted).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest
import torch

from nca_lab.checkpoint_format import pool_name
from nca_lab.safe_load import load_checkpoint
from nca_lab.train import train
from nca_lab.train_config import TrainConfig

TESTS = Path(__file__).resolve().parent
ITERATIONS = 8
FLAGS = [
    "--iterations", str(ITERATIONS), "--image-size", "32", "--seed-size", "32", "--pool-size", "6", "--batch-size", "2",
    "--reseed-every", "2", "--rollout-min", "2", "--rollout-max", "4", "--loss-samples", "64", "--checkpoint-every", "2",
    "--no-export", "--no-progress",
]  # fmt: skip

# One chain of runs: each resumes from what the previous one left (or starts afresh where no
# checkpoint was committed yet) and is killed at the next point; the last run completes.
KILL_POINTS = [
    "step@1",  # before any checkpoint
    "pool@2-partial",
    "pool@2-written",
    "pool@2-renamed",  # a pool on disk, no checkpoint naming it
    "checkpoint@2-partial",
    "checkpoint@2-written",
    "checkpoint@2-renamed",  # committed: resumes from 2
    "pool@4-partial",
    "pool@4-renamed",  # two pools on disk; the checkpoint names the old one
    "checkpoint@4-partial",
    "checkpoint@4-written",
    "checkpoint@4-renamed",  # the new pair committed, the old pool not yet deleted
    "step@5",
    "cleaned@6",
    "finish@8",  # every iteration done, nothing written after the last checkpoint
]


def _run(image: Path, out: Path, pause: str | None = None) -> str:
    """One nca-train process (resuming where a checkpoint exists); killed at `pause` if given.
    Returns its stderr."""
    hook = f"import sys; sys.path.insert(0, {str(TESTS)!r}); import pause_hook; pause_hook.install({pause!r}); " if pause else ""
    cmd = [sys.executable, "-c", hook + "from nca_lab.cli.train import main; main()", str(image), "--out-dir", str(out), *FLAGS]
    if (out / "checkpoint.pt").exists():
        cmd.append("--resume")
    env = {**os.environ, "NCA_LAB_THREADS": "1"}
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    watchdog = threading.Timer(120, proc.kill)
    watchdog.start()
    lines = []
    try:
        for line in proc.stderr:  # type: ignore[union-attr]
            lines.append(line)
            if pause and line.strip() == f"nca-lab-test: paused at {pause}":
                os.kill(proc.pid, signal.SIGKILL)
                break
        rc = proc.wait()
    finally:
        watchdog.cancel()
        proc.stderr.close()  # type: ignore[union-attr]
    err = "".join(lines)
    if pause:
        assert rc == -signal.SIGKILL, f"the run never reached {pause} (exit {rc}):\n{err}"
    else:
        assert rc == 0, err
    return err


def _final_state(out: Path) -> dict:
    ckpt = load_checkpoint(out / "checkpoint.pt")
    pool = load_checkpoint(out / ckpt["pool"])
    ckpt.pop("seconds")  # wall time, the one thing a resume may change
    ckpt["config"].pop("out_dir")
    return {"checkpoint": ckpt, "pool": pool}


def _same(a, b) -> bool:
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and a.shape == b.shape and torch.equal(a, b)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if hasattr(a, "shape"):  # the numpy RNG state's key array
        return (a == b).all()
    return a == b


def test_kills_anywhere_resume_bit_identical_and_leave_no_stray_files(textures_dir, tmp_path):
    image = textures_dir / "bubbly_0101.jpg"
    _run(image, tmp_path / "straight")
    out = tmp_path / "killed"
    for point in KILL_POINTS:
        err = _run(image, out, point)
        assert "fresh pool" not in err and "Traceback" not in err, f"before the kill at {point}:\n{err}"
    err = _run(image, out)
    assert "fresh pool" not in err, err
    straight, resumed = _final_state(tmp_path / "straight"), _final_state(out)
    assert resumed["checkpoint"]["exact_resume"] is True and resumed["checkpoint"]["iteration"] == ITERATIONS
    assert _same(resumed, straight), "a resumed run differs from the uninterrupted one"
    expected = {"checkpoint.pt", pool_name(ITERATIONS), "loss.png", "train_summary.json"}
    assert sorted(p.name for p in out.iterdir()) == sorted(expected)
    assert sorted(p.name for p in (tmp_path / "straight").iterdir()) == sorted(expected)


def _tiny(textures_dir, out: Path, iterations: int) -> TrainConfig:
    return TrainConfig(
        image=str(textures_dir / "bubbly_0101.jpg"), out_dir=str(out), iterations=iterations, image_size=32, seed_size=32, pool_size=6,
        batch_size=2, reseed_every=2, rollout_min=2, rollout_max=4, loss_samples=64, checkpoint_every=2, progress=False, export=False,
    )  # fmt: skip


def test_a_checkpoint_from_before_tagged_pools_resumes_exactly(textures_dir, tmp_path):
    straight = train(_tiny(textures_dir, tmp_path / "s", 4))
    out = tmp_path / "r"
    train(_tiny(textures_dir, out, 2))
    # The layout older versions wrote: pool.pt, a checkpoint without a "pool" entry, a stray .tmp.
    ckpt = load_checkpoint(out / "checkpoint.pt")
    del ckpt["pool"]
    torch.save(ckpt, out / "checkpoint.pt")
    (out / pool_name(2)).rename(out / "pool.pt")
    (out / "checkpoint.tmp").write_bytes(b"")
    resumed = train(_tiny(textures_dir, out, 4), resume=True)
    assert resumed.losses == straight.losses
    assert all(torch.equal(p, q) for p, q in zip(resumed.model.parameters(), straight.model.parameters()))
    assert sorted(p.name for p in out.iterdir()) == sorted(["checkpoint.pt", pool_name(4), "loss.png", "train_summary.json"])


def test_a_corrupt_pool_is_named_and_the_resume_goes_on_inexactly(textures_dir, tmp_path):
    out = tmp_path / "run"
    train(_tiny(textures_dir, out, 2))
    (out / pool_name(2)).write_bytes(b"truncated")
    with pytest.warns(UserWarning, match=rf"{pool_name(2)} is unreadable.*fresh pool"):
        train(_tiny(textures_dir, out, 4), resume=True)
    assert load_checkpoint(out / "checkpoint.pt")["exact_resume"] is False


def test_a_checkpoint_naming_a_path_as_its_pool_is_refused(textures_dir, tmp_path):
    out = tmp_path / "run"
    train(_tiny(textures_dir, out, 2))
    ckpt = load_checkpoint(out / "checkpoint.pt")
    ckpt["pool"] = "../elsewhere/pool.pt"
    torch.save(ckpt, out / "checkpoint.pt")
    with pytest.raises(ValueError, match="not a pool file name"):
        train(_tiny(textures_dir, out, 4), resume=True)
