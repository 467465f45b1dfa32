"""One job runner for the study's job grid (not the Runge-Kutta executor of solvers.py): local
worker processes by default, or a Dask cluster.

A job is a picklable object with a `run()` method; `run_jobs` returns their results in order.
- scheduler None: `workers` local processes (concurrent.futures); 1 runs the jobs here, in
  order, which is what a 2-core machine wants (each job already uses every core).
- scheduler "local": a Dask LocalCluster of `workers` single-threaded worker processes.
- scheduler ADDRESS (e.g. tcp://10.0.0.5:8786): an existing Dask cluster; start one worker per
  GPU there (README, "The study on a cluster").
Jobs are idempotent (see jobs.py): rerunning a grid reuses every finished job's output.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from typing import Protocol, Sequence, TypeVar

R = TypeVar("R", covariant=True)


class Job(Protocol[R]):
    def run(self) -> R: ...


def _run(job: Job[R]) -> R:
    return job.run()


def run_jobs(jobs: Sequence[Job[R]], scheduler: str | None = None, workers: int = 1) -> list[R]:
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if not jobs:
        return []
    if scheduler is None:
        if workers == 1:
            return [job.run() for job in jobs]
        # spawn, not fork: a forked copy of a process whose torch thread pool already ran can hang.
        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            return list(pool.map(_run, jobs))
    return _run_dask(jobs, scheduler, workers)


def _run_dask(jobs: Sequence[Job[R]], scheduler: str, workers: int) -> list[R]:
    from dask.distributed import Client, LocalCluster

    if scheduler == "local":
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, Client(cluster) as client:
            return client.gather(client.map(_run, jobs, pure=False))
    try:
        client = Client(scheduler, timeout="30s")
    except OSError as e:
        raise ValueError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({e})") from None
    with client:
        return client.gather(client.map(_run, jobs, pure=False))
