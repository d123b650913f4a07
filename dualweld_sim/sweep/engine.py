"""Run cases on Dask: a LocalCluster by default (one single-threaded worker process per core),
or an existing cluster by address (``--scheduler`` / ``DASK_SCHEDULER_ADDRESS``).

Faults: a case that raises or hangs comes back as a row with its error (``worker.run_case``);
a worker whose case hung is restarted through its nanny; a worker that dies is Dask's to handle
(its cases are rescheduled on the others; a case that kills ``allowed-failures`` workers comes
back as a KilledWorker error row). Every finished case is handed to ``on_result`` at once, so
an interrupted sweep keeps what finished. Progress (done, failed, remaining, time left) goes to
stderr.
"""
from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from ..errors import InputError

log = logging.getLogger(__name__)
ENV_ADDRESS = "DASK_SCHEDULER_ADDRESS"


def scheduler_address(option: str | None) -> str | None:
    """The scheduler to join: ``--scheduler``, else ``DASK_SCHEDULER_ADDRESS``, else None."""
    return option or os.environ.get(ENV_ADDRESS) or None


@contextlib.contextmanager
def client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A ``distributed.Client``: joined to ``scheduler`` (or DASK_SCHEDULER_ADDRESS), else to
    a new LocalCluster of ``workers`` (default: the CPU count) single-threaded processes."""
    from distributed import Client, LocalCluster

    from .worker import ONE_THREAD_ENV

    for name in ("distributed", "bokeh", "tornado"):   # their INFO lines are not ours
        logging.getLogger(name).setLevel(logging.WARNING)
    addr = scheduler_address(scheduler)
    if addr:
        try:
            c = Client(addr, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot join the Dask scheduler at {addr} ({exc}); start one "
                             "with `dask scheduler`, or leave out --scheduler / "
                             f"{ENV_ADDRESS} for a local cluster") from None
        try:
            yield c
        finally:
            c.close()
        return
    n = workers or os.cpu_count() or 1
    if n < 1:
        raise InputError(f"--workers must be >= 1 (got {n})")
    # the workers import this package as the client does (a checkout run without installing)
    here = str(Path(__file__).resolve().parents[2])
    path = os.pathsep.join([here, *([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH")
                                    else [])])
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=":0",   # no clash with another cluster's 8787
                           silence_logs=logging.ERROR,
                           env={**ONE_THREAD_ENV, "PYTHONPATH": path})
    try:
        with Client(cluster) as c:
            yield c
    finally:
        cluster.close()


def n_workers(c: Any) -> int:
    return max(1, len(c.scheduler_info().get("workers", {})))


class Progress:
    """``sweep: 12/64 done, 1 failed, 52 remaining, 35 s, about 2 min 10 s left`` on stderr,
    at most every ``every_s`` seconds and at the end."""

    def __init__(self, total: int, cached: int = 0, every_s: float = 2.0, label: str = "sweep",
                 cached_failed: int = 0):
        # the cases already on disk (a resumed sweep) count as done, and their failures as
        # failed
        self.total, self.done, self.failed = total, cached, cached_failed
        self.cached = cached
        self.t0 = time.perf_counter()
        self.every_s, self.last = every_s, -1e9
        self.label = label

    def add(self, failed: bool) -> None:
        self.done += 1
        self.failed += int(failed)
        now = time.perf_counter()
        if now - self.last >= self.every_s or self.done == self.total:
            self.last = now
            sys.stderr.write(self.line() + "\n")
            sys.stderr.flush()

    def line(self) -> str:
        el = time.perf_counter() - self.t0
        new = self.done - self.cached
        left = self.total - self.done
        eta = f", about {_dur(el / new * left)} left" if new and left else ""
        return (f"{self.label}: {self.done}/{self.total} done, {self.failed} failed, {left} "
                f"remaining, {_dur(el)}{eta}")


def _dur(s: float) -> str:
    s = max(0.0, s)
    if s < 90:
        return f"{s:.0f} s"
    m, sec = divmod(int(round(s)), 60)
    return f"{m} min {sec} s" if m < 60 else f"{m // 60} h {m % 60} min"


def run_tasks(c: Any, fn: Callable[..., dict], items: Sequence[tuple[str, tuple]],
              on_result: Callable[[str, dict], None], progress: Progress | None = None,
              failed: Callable[[dict], bool] = lambda r: "error" in r,
              priority: int = 0) -> None:
    """Submit ``fn(*args)`` for every ``(key, args)`` (keys unique; Dask runs higher
    ``priority`` first) and hand each result to
    ``on_result(key, result)`` as it arrives. A task Dask gives up on (a worker died under it
    too often, a result that cannot be read) becomes ``{"error": ...}``; a result saying
    ``hung`` gets its worker restarted."""
    if not items:   # everything cached: no client needed
        return
    collect(c, submit(c, fn, items, priority), on_result, progress, failed)


def submit(c: Any, fn: Callable[..., dict], items: Sequence[tuple[str, tuple]],
           priority: int = 0) -> dict:
    """Submit ``fn(*args)`` for every ``(key, args)``: {future: key}, for ``collect``."""
    return {c.submit(fn, *args, key=f"dualweld-{key}", pure=False, priority=priority): key
            for key, args in items}


def collect(c: Any, futs: dict, on_result: Callable[[str, dict], None],
            progress: Progress | None = None,
            failed: Callable[[dict], bool] = lambda r: "error" in r) -> None:
    """Wait for the futures of ``submit``, handing each result to ``on_result`` as it arrives
    (errors and hung cases as in ``run_tasks``)."""
    from distributed import as_completed

    for fut in as_completed(list(futs)):
        key = futs[fut]
        try:
            res = fut.result()
        except Exception as exc:  # noqa: BLE001 - KilledWorker, CommClosedError, ...
            res = {"error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:500]}
        if res.get("hung") and res.get("worker"):
            _restart(c, res["worker"])
        on_result(key, res)
        if progress is not None:
            progress.add(failed(res))
        fut.release()


def _restart(c: Any, addr: str) -> None:
    """Restart a worker whose case thread still runs past its timeout (needs its nanny)."""
    try:
        c.restart_workers([addr], timeout=60, raise_for_error=False)
        sys.stderr.write(f"sweep: restarted worker {addr} (a case hung)\n")
    except Exception as exc:  # noqa: BLE001 - a cluster without nannies: the thread stays
        log.warning("could not restart worker %s after a hung case: %s", addr, exc)
