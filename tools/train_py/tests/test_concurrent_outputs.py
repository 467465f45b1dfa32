"""Runs at once into one output: each nca-eval, nca-study or nca-train folder has one writer (of
three started together, two refuse at once, in one line naming the holder), a killed holder's lock is taken
over, and exports into one manifest merge under a lock, so no entry is lost (output_lock.py,
manifest.py). Real processes, started together."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nca_lab.output_lock import LOCK_NAME, OutputBusyError, exclusive_output
from nca_lab.safe_load import load_checkpoint
from conftest import TINY_EVAL, TRAIN_FLAGS

PKG = Path(__file__).resolve().parents[1]


def command(*args: str) -> list[str]:
    return [sys.executable, "-m", "nca_lab", *args]


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(PKG), "OMP_NUM_THREADS": "1"}


def _run_into(kind: str, trained: Path, textures_dir: Path, tmp_path: Path, out: Path) -> tuple[list[str], str, str]:
    """The command line of one run of `kind` into `out`, its command name and its output flag."""
    if kind == "eval":
        return command("eval", str(trained / "export"), *TINY_EVAL, "--textures-dir", str(textures_dir), "--out", str(out)), "nca-eval", "--out"
    if kind == "train":
        return command("train", str(textures_dir / "bubbly_0101.jpg"), *TRAIN_FLAGS, "--out-dir", str(out)), "nca-train", "--out-dir"
    results = tmp_path / "results"
    if not results.exists():
        done = subprocess.run(command("eval", str(trained / "export"), *TINY_EVAL, "--textures-dir", str(textures_dir), "--out", str(results)), env=env(), capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
    return command("study", "--from-eval", str(results), "--out", str(out)), "nca-study", "--out"


def _what_it_wrote(kind: str, out: Path) -> None:
    """What the one run that went ahead wrote is all there and is its own."""
    if kind == "eval":
        rows = json.loads((out / "results.json").read_text())
        assert len(rows) == 1 and rows[0]["model"] == "run"  # the model folder run/export is labelled by its run
    elif kind == "train":
        assert load_checkpoint(out / "checkpoint.pt")["iteration"] == 2 and (out / "export" / "model.json").exists()
    else:
        assert "Table II" in (out / "tables.md").read_text()


@pytest.mark.parametrize("kind", ["eval", "train", "study"])
def test_three_runs_into_one_folder_one_runs_two_refuse_naming_it(kind, trained, textures_dir, tmp_path):
    out = tmp_path / "out"
    argv, name, flag = _run_into(kind, trained, textures_dir, tmp_path, out)
    # The first holds the folder (it is stopped right after taking the lock); the next two meet it.
    first = subprocess.Popen(argv, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not ((out / LOCK_NAME).exists() and (out / LOCK_NAME).read_text().startswith("{")):
        assert time.monotonic() < deadline and first.poll() is None, "the first run never took the lock"
        time.sleep(0.05)
    os.kill(first.pid, signal.SIGSTOP)
    try:
        others = [subprocess.Popen(argv, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
        results = [p.communicate(timeout=300) + (p.returncode,) for p in others]
    finally:
        os.kill(first.pid, signal.SIGCONT)
    _, err_first = first.communicate(timeout=600)
    assert first.returncode == 0, err_first
    for stdout, stderr, code in results:
        line = stderr.strip()
        assert code == 2 and len(line.splitlines()) == 1, stderr
        assert line.startswith(f"error: {flag} {out} is in use by {name} (PID {first.pid}, started "), line
        assert "results in" not in stdout and "tables (Markdown" not in stdout
    _what_it_wrote(kind, out)


def test_the_lock_of_a_killed_run_is_taken_over(tmp_path):
    folder = tmp_path / "held"
    holder = subprocess.Popen(
        [sys.executable, "-c", f"import time; from nca_lab.output_lock import exclusive_output\nwith exclusive_output({str(folder)!r}, '--out'):\n    print('held', flush=True); time.sleep(600)"],
        env=env(), stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
    with pytest.raises(OutputBusyError, match=rf"--out {folder} is in use by .*\(PID {holder.pid}, started "):
        with exclusive_output(folder, "--out"):
            pass
    holder.send_signal(signal.SIGKILL)
    holder.wait(timeout=30)
    with exclusive_output(folder, "--out") as out:
        assert out == folder


def test_exports_at_once_into_one_manifest_lose_no_entry(trained, textures_dir, tmp_path):
    manifest = tmp_path / "models" / "manifest.json"
    manifest.parent.mkdir()
    manifest.write_text('{"version": 1, "models": []}\n')
    runs = [
        subprocess.Popen(
            command("export", str(trained / "checkpoint.pt"), "--out", str(tmp_path / "models" / f"m{i}"), "--manifest", str(manifest), "--textures-dir", str(textures_dir)),
            env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        for i in range(3)
    ]
    for p in runs:
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
    ids = [m["id"] for m in json.loads(manifest.read_text())["models"]]
    assert ids == ["m0", "m1", "m2"]
