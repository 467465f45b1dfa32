"""Jobs that SIGKILL the worker process running them, for the worker-fault tests
(test_worker_faults.py). Imported by the workers (spawned processes and Dask workers get the
test process's sys.path); production code never imports this module.

KillAt wraps a real study job: it installs a run_events hook that kills the process at one
event of the job (a checkpoint's save, a model's cached evaluation results), the first time
only, and leaves a marker file with the killed PID so the test knows the kill happened.
"""

from __future__ import annotations

import os
import signal
from dataclasses import dataclass
from pathlib import Path

from nca_lab import run_events


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


class _KillOnce(run_events.RunEvents):
    def __init__(self, event: str, marker: Path):
        self.event, self.marker = event, marker

    def reached(self, event: str) -> None:
        if event == self.event:
            try:
                fd = os.open(self.marker, os.O_WRONLY | os.O_CREAT | os.O_EXCL)
            except FileExistsError:
                return  # killed once already: this is the rerun
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            _die()


@dataclass
class KillAt:
    job: object
    event: str
    marker: str

    def run(self):
        previous = run_events.install(_KillOnce(self.event, Path(self.marker)))
        try:
            return self.job.run()
        finally:
            run_events.install(previous)


@dataclass
class AlwaysDies:
    """A job that kills every worker it runs on (as one needing more memory than there is)."""

    def run(self) -> int:
        _die()
        return 0


@dataclass
class DiesOnce:
    """Returns `value`, after killing the first worker that runs it."""

    value: int
    marker: str

    def run(self) -> int:
        _KillOnce("now", Path(self.marker)).reached("now")
        return self.value


@dataclass
class Fails:
    """A job's own error (bad input): the run's error, not a worker fault to retry."""

    def run(self) -> int:
        raise ValueError("this job's own error")
