"""One BLAS thread around a computation, so that its bits do not depend on the thread count.

OpenBLAS splits LAPACK's Cholesky (``potrf``), triangular solves (``trsm``) and symmetric
eigen-decompositions (``syevr``) over its threads, and the sums come out in a different order for
each thread count: the scan seam's smoothing spline moved by ~1e-7 between
``OPENBLAS_NUM_THREADS=1`` and 2, and a check's worst time with it. Inside
:func:`single_blas_thread` every OpenBLAS loaded in the process (numpy's and scipy's builds,
prefixed ``openblas_`` or ``scipy_openblas_``, 32 or 64 bit integers) runs on one thread, the
order a one-core machine uses; the counts are restored on leaving. Without the control symbols
(another BLAS, or no ``/proc/self/maps``) it changes nothing.
"""
from __future__ import annotations

import ctypes
import functools
import os
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TypeVar

_PREFIXES = ("openblas", "scipy_openblas")
_SUFFIXES = ("", "64_", "_64")
_LOCK = threading.RLock()
F = TypeVar("F", bound=Callable)


def _loaded_openblas() -> list[str]:
    """Paths of the OpenBLAS shared libraries mapped into this process (Linux)."""
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as fh:
            paths = {ln.split(None, 5)[5].strip() for ln in fh if len(ln.split(None, 5)) == 6}
    except OSError:
        return []
    return sorted(p for p in paths if "openblas" in os.path.basename(p).lower()
                  and ".so" in os.path.basename(p))


@functools.lru_cache(maxsize=None)
def _controls(path: str) -> tuple[Callable[[], int], Callable[[int], None]] | None:
    """(get, set) of one library's thread count, or None if it exports neither."""
    try:
        lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_GLOBAL)
    except OSError:
        return None
    for pre in _PREFIXES:
        for suf in _SUFFIXES:
            get = getattr(lib, f"{pre}_get_num_threads{suf}", None)
            put = getattr(lib, f"{pre}_set_num_threads{suf}", None)
            if get is not None and put is not None:
                get.restype, get.argtypes = ctypes.c_int, []
                put.restype, put.argtypes = None, [ctypes.c_int]
                return get, put
    return None


@contextmanager
def single_blas_thread() -> Iterator[None]:
    """Run the block with every loaded OpenBLAS on one thread (re-entrant)."""
    import numpy.linalg  # noqa: F401  (load both builds first, so both are found)
    import scipy.linalg  # noqa: F401

    with _LOCK:
        found = [c for c in (_controls(p) for p in _loaded_openblas()) if c is not None]
        before = [(put, get()) for get, put in found]
        for put, _ in before:
            put(1)
        try:
            yield
        finally:
            for put, n in before:
                put(n)


def one_blas_thread(fn: F) -> F:
    """Decorator: ``fn`` runs inside :func:`single_blas_thread`."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with single_blas_thread():
            return fn(*args, **kwargs)
    return wrapper  # type: ignore[return-value]
