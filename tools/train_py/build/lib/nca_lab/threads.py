"""Thread settings for CPU training: intra-op threads = cores, no inter-op oversubscription."""

from __future__ import annotations

import os

import torch

_done = False


def configure_threads() -> None:
    global _done
    if _done:
        return
    n = int(os.environ.get("NCA_LAB_THREADS", os.cpu_count() or 1))
    torch.set_num_threads(n)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:
        pass  # already set by an earlier parallel region; harmless
    _done = True
