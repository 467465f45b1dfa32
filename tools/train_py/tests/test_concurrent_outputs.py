"""Runs at once into one output: each nca-eval, nca-study or nca-train folder has one writer (a
second run refuses at once, in one line naming the holder), a killed holder's lock is taken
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
from conftest import TINY_EVAL

PKG = Path(__file__).resolve().parents[1]


def command(*args: str) -> list[str]:
    return [sys.executable, "-m", "nca_lab", *args]


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(PKG), "OMP_NUM_THREADS": "1"}


def test_three_evaluations_into_one_folder_one_runs_two_refuse_naming_it(trained, textures_dir, tmp_path):
    out = tmp_path / "eval"
    argv = command("eval", str(trained / "export"), *TINY_EVAL, "--textures-dir", str(textures_dir), "--out", str(out))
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
    out_first, err_first = first.communicate(timeout=600)
    assert first.returncode == 0, err_first
    assert "results in" in out_first
    for stdout, stderr, code in results:
        line = stderr.strip()
        assert code == 2 and len(line.splitlines()) == 1, stderr
        assert line.startswith(f"error: --out {out} is in use by nca-eval (PID {first.pid}, started "), line
        assert "results in" not in stdout
    # What the one that ran wrote is all there and is its own.
    rows = json.loads((out / "results.json").read_text())
    assert len(rows) == 1 and rows[0]["model"] == "run"  # the model folder run/export is labelled by its run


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
