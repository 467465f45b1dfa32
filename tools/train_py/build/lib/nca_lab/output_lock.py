"""One writer per output folder. Two runs of nca-eval, nca-study or nca-train into one folder
would each write its own results over the other's and both report success; so each takes an
exclusive lock on its folder first, and a second run refuses at once with one line naming
the holder (its command, PID and start time). The lock is an flock on the folder itself: the
kernel drops it when its process ends, however it ends, so the lock of a killed run never
blocks the next one. While it is held, `.nca-lock` in the folder names the holder; the holder
removes it before letting go (a killed one leaves it, and the next holder rewrites it)."""

from __future__ import annotations

import contextlib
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


def _holder(info: Path) -> str:
    try:
        held = json.loads(info.read_text(encoding="utf-8")[:4096])
        return f"{held['command']} (PID {held['pid']}, started {held['started']})"
    except (ValueError, KeyError, TypeError, OSError):
        return "another run (its details are not written yet)"


@contextmanager
def exclusive_output(folder: str | Path, flag: str) -> Iterator[Path]:
    """Holds the lock of `folder` (created if missing) for the block; OutputBusyError at once when another run holds it."""
    out = Path(folder)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    info = out / LOCK_NAME
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputBusyError(f"{flag} {out} is in use by {_holder(info)}; wait for it to finish or choose another folder") from None
        command = Path(sys.argv[0]).name[:100] or "python"
        started = time.strftime("%Y-%m-%d %H:%M:%S %Z", time.localtime())
        try:
            try:
                info.write_text(json.dumps({"pid": os.getpid(), "started": started, "command": command}))
            except OSError as e:  # a full disk: say which file (and leave no empty one: finally)
                raise OSError(e.errno, e.strerror, str(info)) from None
            yield out
        finally:
            info.unlink(missing_ok=True)  # while still held: the next holder's details are never removed
            if created:
                # A run refused before it wrote anything leaves no folder behind either.
                with contextlib.suppress(OSError):
                    out.rmdir()
    finally:
        os.close(fd)  # releases the lock
