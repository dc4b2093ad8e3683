"""The process's background threads: work that runs beside a map step's own thread."""

from __future__ import annotations

import functools
import os
from concurrent.futures import ThreadPoolExecutor


@functools.cache
def background() -> ThreadPoolExecutor:
    """Threads for the sight lines and the fit's restart check (NumPy, SciPy and torch release
    the GIL), made on first use: a pool made and joined every frame cost 0.4 ms a time."""
    return ThreadPoolExecutor(max_workers=2, thread_name_prefix="gpnav-background")


os.register_at_fork(after_in_child=background.cache_clear)  # a forked child has none of them
