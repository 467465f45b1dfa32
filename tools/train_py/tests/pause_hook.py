"""A run_events hook that stops a training process at one named event, for tests that SIGKILL
it there (test_crash_resume.py). Installed by the test's subprocess before the CLI runs;
production code never imports this module.

At the event it says so on stderr and waits to be killed. A save's event `<file>-partial`
(e.g. checkpoint@2-partial) is the instant after the first write into its temporary file:
a save interrupted half way.
"""

from __future__ import annotations

import sys
import time

from nca_lab import run_events


def pause(event: str) -> None:
    print(f"nca-lab-test: paused at {event}", file=sys.stderr, flush=True)
    while True:
        time.sleep(60)


class _PausingFile:
    """A file that pauses after its first write."""

    def __init__(self, f, event: str):
        self.f, self.event, self.written = f, event, False

    def write(self, data) -> int:
        n = self.f.write(data)
        if not self.written:
            self.written = True
            self.f.flush()
            pause(self.event)
        return n

    def flush(self) -> None:
        self.f.flush()


class PauseAt(run_events.RunEvents):
    def __init__(self, event: str):
        self.event = event

    def reached(self, event: str) -> None:
        if event == self.event:
            pause(event)

    def writing(self, file, event: str):
        return _PausingFile(file, self.event) if self.event == f"{event}-partial" else file


def install(event: str) -> None:
    run_events.install(PauseAt(event))
