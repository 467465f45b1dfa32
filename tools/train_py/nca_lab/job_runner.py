"""One job runner for the study's job grid (not the Runge-Kutta executor of solvers.py): local
worker processes by default, or a Dask cluster.

A job is a picklable object with a `run()` method; `run_jobs` returns their results in order.
- scheduler None: `workers` local processes (concurrent.futures); 1 runs the jobs here, in
  order, which is what a 2-core machine wants (each job already uses every core).
- scheduler "local": a Dask LocalCluster of `workers` single-threaded worker processes.
- scheduler ADDRESS (e.g. tcp://10.0.0.5:8786): an existing Dask cluster; start one worker per
  GPU there (README, "The study on a cluster").
Jobs are idempotent (see jobs.py): rerunning a grid reuses every finished job's output, and a
job that was cut off resumes from its checkpoint or starts again. So a worker that dies (a
SIGKILL, the kernel's out-of-memory killer) costs only the work since that checkpoint: its jobs
run again on a fresh worker (the local pool restarts; Dask's nanny restarts the worker and its
scheduler reschedules them). A worker that keeps dying, or a scheduler that cannot be reached
or goes away, ends the run with a JobRunnerError, one line, and a rerun resumes.
"""

from __future__ import annotations

import multiprocessing
import sys
from concurrent.futures import FIRST_EXCEPTION, CancelledError, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Protocol, Sequence, TypeVar

R = TypeVar("R", covariant=True)

# Local pool restarts in a row with no job finishing in between before the run gives up: a job
# that kills its worker every time (it needs more memory than there is) must not loop forever.
MAX_WORKER_DEATHS = 3
CONNECT_TIMEOUT_S = 30.0
RERUN = "the finished jobs' outputs are kept: rerun the same command to resume"


class JobRunnerError(RuntimeError):
    """The run's workers or scheduler failed (not a job's own error); the CLIs print one line."""


class Job(Protocol[R]):
    def run(self) -> R: ...


def _run(job: Job[R]) -> R:
    return job.run()


def run_jobs(jobs: Sequence[Job[R]], scheduler: str | None = None, workers: int = 1, connect_timeout: float = CONNECT_TIMEOUT_S) -> list[R]:
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if not jobs:
        return []
    if scheduler is None:
        if workers == 1:
            return [job.run() for job in jobs]
        return _run_local_pool(jobs, workers)
    return _run_dask(jobs, scheduler, workers, connect_timeout)


def _run_local_pool(jobs: Sequence[Job[R]], workers: int) -> list[R]:
    """The jobs on `workers` processes; when one dies the pool breaks (every job on it is lost,
    its siblings' too), so a fresh pool runs every job that has not finished."""
    results: dict[int, R] = {}
    deaths = 0
    while len(results) < len(jobs):
        todo = [i for i in range(len(jobs)) if i not in results]
        # spawn, not fork: a forked copy of a process whose torch thread pool already ran can hang.
        with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=multiprocessing.get_context("spawn")) as pool:
            futures: dict[Future, int] = {pool.submit(_run, jobs[i]): i for i in todo}
            wait(futures, return_when=FIRST_EXCEPTION)
            broken = False
            for future, i in futures.items():
                if not future.done():
                    continue
                error = future.exception()
                if error is None:
                    results[i] = future.result()
                elif isinstance(error, BrokenProcessPool):
                    broken = True
                else:  # the job's own error (bad input, a diverged training): the run's error
                    pool.shutdown(cancel_futures=True)
                    raise error
            if not broken:
                continue  # no worker died and no job failed: every job finished
            finished_since = len(results) - (len(jobs) - len(todo))
            deaths = 0 if finished_since else deaths + 1
            if deaths >= MAX_WORKER_DEATHS:
                raise JobRunnerError(f"a worker process died {deaths} times in a row with no job finishing (killed, or out of memory?); {RERUN}")
            left = len(jobs) - len(results)
            print(f"nca-lab: a worker process died; restarting the workers for the {left} unfinished job(s), which resume from what they saved", file=sys.stderr, flush=True)
    return [results[i] for i in range(len(jobs))]


def _run_dask(jobs: Sequence[Job[R]], scheduler: str, workers: int, connect_timeout: float) -> list[R]:
    from dask.distributed import Client, KilledWorker, LocalCluster
    from distributed.comm.core import CommClosedError

    def gather(client: Client, where: str) -> list[R]:
        try:
            return client.gather(client.map(_run, jobs, pure=False))
        except KilledWorker as e:  # the scheduler's allowed-failures: the job killed every worker it ran on
            raise JobRunnerError(f"a job's worker died each time it ran (killed, or out of memory?): {e}; {RERUN}") from None
        except (CommClosedError, CancelledError) as e:  # cancelled (distributed's FutureCancelledError): the scheduler left
            # Not any OSError: a job's own (a full disk) comes through gather too, and is the job's error.
            _quiet_dask_logs()  # its reconnect attempts log tracebacks as the client closes
            raise JobRunnerError(f"the Dask scheduler {where} went away in the middle of the run ({type(e).__name__}); {RERUN}") from None

    if scheduler == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        try:
            with Client(cluster) as client:
                return gather(client, "of the LocalCluster")
        finally:
            _close_cluster(cluster)
    try:
        client = Client(scheduler, timeout=f"{connect_timeout}s")
    except OSError as e:
        raise JobRunnerError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({e})") from None
    with client:
        return gather(client, f"at {scheduler}")


def _close_cluster(cluster) -> None:
    """Closes a LocalCluster whose run has ended, one way or the other. Its close can fail when a
    nanny is still restarting a worker that just died ("AssertionError: can only join a started
    process", from the nanny's kill): that must not replace the run's outcome, which is known by
    now, so the failure is dropped; the worker processes are the cluster's children and end with it."""
    try:
        cluster.close()
    except Exception:  # noqa: BLE001 (any teardown failure of distributed's, see above)
        _quiet_dask_logs()


def _quiet_dask_logs() -> None:
    import logging

    for name in ("distributed", "distributed.client", "distributed.core", "distributed.batched"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
