"""How many threads one run may use for its own parallel parts (feed-forward chunks, the
planned / simulated geometry): ``DUALWELD_THREADS`` when set (a sweep's worker sets 1, so that a
single-threaded Dask worker is not oversubscribed), else the caller's default. Results do not
depend on it (each thread has its own MjData; the parts are independent)."""
from __future__ import annotations

import os

ENV = "DUALWELD_THREADS"


def max_threads(default: int) -> int:
    """``DUALWELD_THREADS`` (a positive integer) if set, else ``default``."""
    v = os.environ.get(ENV, "").strip()
    if v.isdigit() and int(v) > 0:
        return int(v)
    return default
