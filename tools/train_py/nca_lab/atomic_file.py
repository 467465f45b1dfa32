"""Files replaced whole or not at all (results caches, the manifest, migrated model files)."""

from __future__ import annotations

import os
from pathlib import Path


def write_atomic(path: Path, data: str | bytes) -> None:
    """A reader (or a rerun after a kill) sees the old file or the new one, never half of one:
    a temporary file beside it, flushed to disk, then renamed over it; text is written as UTF-8."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
