"""Files replaced whole or not at all: every file the CLIs write (checkpoints and pools, results
and their caches, tables, figures, the manifest, model folders), so a kill or a full disk leaves
the previous file or none, never half of one."""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import BinaryIO, Callable

from .run_events import events


TEMPORARY_SUFFIX = ".tmp"


def temporaries_of(path: Path) -> list[Path]:
    """The temporary files of saves of `path` that never finished (.NAME.PID.tmp: a killed writer's)."""
    prefix = f".{path.name}."
    return [
        p for p in path.parent.iterdir()
        if p.name.startswith(prefix) and p.name.endswith(TEMPORARY_SUFFIX) and p.name[len(prefix) : -len(TEMPORARY_SUFFIX)].isdigit()
    ]  # fmt: skip


def write_atomic(path: Path, data: str | bytes | Callable[[BinaryIO], object], event: str | None = None) -> None:
    """A reader (or a rerun after a kill) sees the old file or the new one, never half of one:
    a temporary file beside it, flushed to disk, then renamed over it. `data` is text (written as
    UTF-8), bytes, or a writer called with the open file (say, lambda f: torch.save(obj, f)).

    With `event`, the save reports its instants to run_events (event, then -written, -renamed):
    the training checkpoint's points where a kill must be survivable."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}{TEMPORARY_SUFFIX}")
    try:
        with open(tmp, "wb") as f:
            out = events().writing(f, event) if event else f
            if callable(data):
                data(out)
            else:
                out.write(data.encode("utf-8") if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        if event:
            events().reached(f"{event}-written")
        os.replace(tmp, path)
    except BaseException as e:
        tmp.unlink(missing_ok=True)  # an interrupted save keeps the previous file and leaves nothing
        os_error = _os_error_in(e)
        if os_error is not None and (os_error is not e or os_error.filename is None):
            # torch.save reports a full disk as a RuntimeError of its zip writer, the OSError
            # only in its context, and a plain write's OSError names no file: the caller gets
            # the OSError, naming the file it was writing.
            raise OSError(os_error.errno, os_error.strerror, str(path)) from None
        raise
    if event:
        events().reached(f"{event}-renamed")


def write_csv(path: Path, rows: list[dict], columns: list[str]) -> None:
    """A CSV of `rows` (a header of `columns`; None is an empty cell), replaced whole."""
    text = io.StringIO()
    w = csv.DictWriter(text, fieldnames=columns)
    w.writeheader()
    w.writerows(rows)
    write_atomic(path, text.getvalue())


def save_figure(fig, path: Path, dpi: int) -> None:
    """A matplotlib figure as a PNG, replaced whole."""
    write_atomic(path, lambda f: fig.savefig(f, dpi=dpi, format="png"))


def _os_error_in(e: BaseException) -> OSError | None:
    """The OSError in an exception's chain (itself, its cause or its context), if any."""
    seen: set[int] = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, OSError):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None
