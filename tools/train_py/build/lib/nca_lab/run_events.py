"""The instants of a training run or an evaluation at which a process may die, and the one hook
told of each.

A kill at any of them must leave a run that resumes bit for bit; tests prove it by installing a
hook that stops the process there (tests/pause_hook.py). Production never installs one: the
default hook does nothing.

Events, with N the iteration: step@N (iteration N computed, not yet applied), finish@N (all
iterations done, before the outputs), cleaned@N (the save of N complete, the old pool deleted),
and for each file of the save at N (pool@N, checkpoint@N): `writing` while its temporary file is
written, then <file>-written (complete, not yet renamed) and <file>-renamed (in place). An
evaluation reports the same three for each model's cached results (eval-partial, eval_cache.py).
"""

from __future__ import annotations

from typing import BinaryIO


class RunEvents:
    """Told of each event of a run; this one ignores them all."""

    def reached(self, event: str) -> None:
        pass

    def writing(self, file: BinaryIO, event: str) -> BinaryIO:
        """The file a save named `event` writes through (a hook may wrap it to act mid-write)."""
        return file


_hook = RunEvents()


def install(hook: RunEvents) -> RunEvents:
    """Make `hook` the one every run reports to; returns the one it replaces."""
    global _hook
    previous, _hook = _hook, hook
    return previous


def events() -> RunEvents:
    return _hook
