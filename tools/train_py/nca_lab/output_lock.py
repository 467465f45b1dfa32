"""One writer per output folder. Two runs of nca-eval, nca-study or nca-train into one folder
would each write its own results over the other's and both report success; so each takes an
exclusive lock on its folder first, and a second run refuses at once with one line naming
the holder (its command, PID and start time). The lock is an flock on `.nca-lock` in the
folder: the kernel drops it when its process ends, however it ends, so the lock of a killed
run never blocks the next one. The file itself stays (removing it would race with a run
opening it) and holds the last holder's details."""

from __future__ import annotations

import fcntl
import json
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

LOCK_NAME = ".nca-lock"


class OutputBusyError(ValueError):
    """Another run holds the output folder (a ValueError: the CLIs print it as one error line)."""


def _holder(fd: int) -> str:
    try:
        info = json.loads(os.pread(fd, 4096, 0).decode("utf-8") or "{}")
        return f"{info['command']} (PID {info['pid']}, started {info['started']})"
    except (ValueError, KeyError, TypeError, OSError):
        return "another run (its details are not readable yet)"


@contextmanager
def exclusive_output(folder: str | Path, flag: str) -> Iterator[Path]:
    """Holds the lock of `folder` (created if missing) for the block; OutputBusyError at once when another run holds it."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    fd = os.open(out / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = _holder(fd)
        os.close(fd)
        raise OutputBusyError(f"{flag} {out} is in use by {holder}; wait for it to finish or choose another folder") from None
    try:
        command = Path(sys.argv[0]).name[:100] or "python"
        started = time.strftime("%Y-%m-%d %H:%M:%S %Z", time.localtime())
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps({"pid": os.getpid(), "started": started, "command": command}).encode("utf-8"), 0)
        yield out
    finally:
        os.close(fd)  # releases the lock
