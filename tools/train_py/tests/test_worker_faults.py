"""Worker faults in the study (job_runner.py): a worker SIGKILLed in the middle of a training
job and of an evaluation job, on local worker processes and on a Dask LocalCluster; a Dask
scheduler that cannot be reached or goes away; a job that kills every worker it runs on.

The kills are real SIGKILLs of the worker processes. fault_jobs.KillAt wraps the study's own
jobs and kills its worker at one instant of the job (nca_lab/run_events.py): while a checkpoint
is saved, or a model's evaluation results are. After every kill the study must finish (or, for
a lost scheduler, a rerun must), with rows and tables equal to an undisturbed run's.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fault_jobs import AlwaysDies, DiesOnce, Fails, KillAt
from nca_lab import study
from nca_lab.job_runner import MAX_WORKER_DEATHS, JobRunnerError, run_jobs
from nca_lab.jobs import EvalJob
from nca_lab.study import Execution, run_study

BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def undisturbed(textures_dir, tmp_path_factory) -> tuple[list[dict], str]:
    """The smoke study on two local worker processes, nothing killed: its rows and tables.md."""
    out = tmp_path_factory.mktemp("undisturbed")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("NCA_LAB_THREADS", "1")  # one thread per worker on every path: the same kernels
        res = run_study("smoke", textures_dir, out, progress=False, ex=Execution(workers=2, train_group=1))
    return res["rows"], (out / "tables.md").read_text()


def _stray_files(out: Path) -> list[str]:
    return sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.name.endswith(".tmp") or p.name == ".nca-lock")


@pytest.mark.parametrize(
    "scheduler, train_event, eval_event",
    [
        # The checkpoint of iteration 2 complete in its temporary file, not yet renamed: the
        # killed model starts again; one model's results saved, the others' not yet.
        (None, "checkpoint@2-written", "eval-partial-renamed"),
        # The checkpoint committed: the killed model resumes from iteration 2; the first
        # model's results written but not renamed: every model is evaluated again.
        ("local", "checkpoint@2-renamed", "eval-partial-written"),
    ],
    ids=["local-processes", "dask-local-cluster"],
)
def test_a_worker_killed_mid_training_and_mid_evaluation_changes_no_result(
    scheduler, train_event, eval_event, undisturbed, textures_dir, tmp_path, monkeypatch, capfd
):
    monkeypatch.setenv("NCA_LAB_THREADS", "1")
    train_marker, eval_marker = tmp_path / "train.killed", tmp_path / "eval.killed"
    make_training_jobs = study.training_jobs

    def training_jobs(*args, **kwargs):
        jobs = make_training_jobs(*args, **kwargs)
        return [KillAt(jobs[0], train_event, str(train_marker)), *jobs[1:]]

    monkeypatch.setattr(study, "training_jobs", training_jobs)
    monkeypatch.setattr(study, "EvalJob", lambda cfg: KillAt(EvalJob(cfg), eval_event, str(eval_marker)))
    out = tmp_path / "study"
    res = run_study("smoke", textures_dir, out, progress=False, ex=Execution(scheduler=scheduler, workers=2, train_group=1))

    for marker in (train_marker, eval_marker):  # the kills happened, in a worker
        assert marker.exists(), f"{marker.name}: no worker was killed"
        assert int(marker.read_text()) != os.getpid()
    rows, tables = undisturbed
    assert res["rows"] == rows
    assert (out / "tables.md").read_text() == tables
    assert _stray_files(out) == [], "the reruns leave no temporary file or lock behind"
    if scheduler is None:
        assert "a worker process died; restarting the workers" in capfd.readouterr().err


def test_jobs_run_again_after_their_worker_dies_and_keep_their_order(tmp_path):
    jobs = [DiesOnce(k, str(tmp_path / f"{k}.killed")) if k in (1, 3) else DiesOnce(k, str(tmp_path / "never")) for k in range(5)]
    (tmp_path / "never").write_text("")  # these never kill
    assert run_jobs(jobs, None, workers=2) == [0, 1, 2, 3, 4]
    assert (tmp_path / "1.killed").exists() and (tmp_path / "3.killed").exists()


def test_a_job_that_kills_every_worker_ends_the_run_with_one_error():
    with pytest.raises(JobRunnerError, match=f"died {MAX_WORKER_DEATHS} times in a row .* rerun the same command to resume"):
        run_jobs([AlwaysDies(), AlwaysDies()], None, workers=2)


def test_a_job_that_kills_every_dask_worker_ends_the_run_with_one_error():
    with pytest.raises(JobRunnerError, match="worker died each time it ran .* rerun the same command to resume"):
        run_jobs([AlwaysDies()], "local", workers=1)


def test_a_jobs_own_error_is_not_retried():
    with pytest.raises(ValueError, match="this job's own error"):
        run_jobs([Fails(), Fails()], None, workers=2)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cli_error(done: subprocess.CompletedProcess | subprocess.Popen, stderr: str) -> str:
    assert done.returncode == 2, stderr
    assert "Traceback" not in stderr, stderr
    return stderr.strip().splitlines()[-1]


def test_an_unreachable_scheduler_is_one_line(textures_dir, tmp_path):
    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    cmd = [str(BIN / "nca-study"), "--preset", "smoke", "--textures-dir", str(textures_dir), "--out", str(tmp_path / "s"),
           "--scheduler", address, "--scheduler-timeout", "1", "--no-progress"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert _cli_error(done, done.stderr).startswith(f"error: --scheduler {address}: cannot reach a Dask scheduler there (Timed out")


class _Cluster:
    """A real Dask scheduler and one worker (with its nanny), each its own process group."""

    def __init__(self, tmp: Path):
        self.address = f"tcp://127.0.0.1:{_free_port()}"
        env = {**os.environ, "NCA_LAB_THREADS": "1"}
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True, "env": env, "cwd": tmp}
        port = self.address.rsplit(":", 1)[1]
        self.scheduler = subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"], **quiet)
        self.worker = subprocess.Popen([str(BIN / "dask"), "worker", self.address, "--nthreads", "1", "--no-dashboard"], **quiet)

    def kill(self, proc: subprocess.Popen) -> None:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()

    def close(self) -> None:
        self.kill(self.worker)
        self.kill(self.scheduler)


def test_a_scheduler_that_goes_away_is_one_line_and_a_rerun_resumes(undisturbed, textures_dir, tmp_path):
    out = tmp_path / "study"
    first = _Cluster(tmp_path)
    try:
        cmd = [str(BIN / "nca-study"), "--preset", "smoke", "--textures-dir", str(textures_dir), "--out", str(out),
               "--scheduler", first.address, "--train-group", "1", "--no-progress"]  # fmt: skip
        run = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 300
        while not (finished := list(out.glob("models/*/export/model.json"))):  # one model done, the next one training
            assert run.poll() is None, run.communicate()
            assert time.monotonic() < deadline, "no model was trained"
            time.sleep(0.05)
        first.kill(first.scheduler)
        stamps = {p: p.stat().st_mtime_ns for p in finished}
        _, stderr = run.communicate(timeout=120)
        line = _cli_error(run, stderr)
        assert line.startswith(f"error: the Dask scheduler at {first.address} went away in the middle of the run"), stderr
        assert line.endswith("rerun the same command to resume")
        assert not (out / "eval" / "results.json").exists()
    finally:
        first.close()  # its worker too: a worker left without its scheduler is no use to the rerun

    second = _Cluster(tmp_path)
    try:
        cmd[cmd.index(first.address)] = second.address
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
    finally:
        second.close()
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps, "the rerun reuses the models finished before the scheduler went away"
    assert (out / "tables.md").read_text() == undisturbed[1]
