"""What a Dask worker runs for one case: the case's scene through ``pipeline.run``, in-process,
on one thread (numpy / BLAS, MuJoCo's feed-forward and the geometry threads), within a timeout.

Returns plain data (picklable, no paths of the worker): the report of the run, its timings and
the worker's address, or the error. A case that raises becomes ``{"error": ...}``; one that runs
past ``timeout_s`` returns ``{"error": "timeout ...", "hung": True}`` while its thread is left
behind, and the client restarts that worker (``engine``), so a hang costs one worker restart.
"""
from __future__ import annotations

import os
import tempfile
import threading
import time
import traceback
from pathlib import Path
from typing import Any

#: environment of a worker process: one thread everywhere (set before numpy loads, in
#: engine's LocalCluster and in ``dask worker`` via these names; single_blas_thread at run)
ONE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                  "DUALWELD_THREADS": "1", "MUJOCO_GL": "egl"}


def _one_thread() -> None:
    for k, v in ONE_THREAD_ENV.items():
        if k == "MUJOCO_GL":
            os.environ.setdefault(k, v)
        else:
            os.environ[k] = v


def _run(text: str) -> dict[str, Any]:
    import logging

    from .. import pipeline, scene
    from ..seams.blas_threads import single_blas_thread

    logging.getLogger("dualweld_sim").setLevel(logging.ERROR)
    with tempfile.TemporaryDirectory(prefix="dualweld-case-") as d:
        p = Path(d) / "scene.toml"
        p.write_text(text, encoding="utf-8")
        with single_blas_thread():
            sc = scene.load(p)
            res = pipeline.run(sc, Path(d) / "out", video=False, progress=False)
    return {"report": res.report, "timings": res.timings}


def run_case(case_id: str, text: str, timeout_s: float) -> dict[str, Any]:
    """Run one case (its resolved scene TOML ``text``): ``{"id", "report", "timings",
    "wall_s", "worker"}`` or ``{"id", "error", ...}``."""
    _one_thread()
    try:
        from distributed import get_worker

        worker = get_worker().address
    except (ImportError, ValueError):
        worker = ""
    box: dict[str, Any] = {}

    def work() -> None:
        try:
            box.update(_run(text))
        except BaseException as exc:  # noqa: BLE001 - the row carries it
            from ..errors import InputError

            kind = "input error" if isinstance(exc, InputError) else type(exc).__name__
            box["error"] = f"{kind}: {' '.join(str(exc).split()) or type(exc).__name__}"
            box["traceback"] = traceback.format_exc(limit=8)

    t0 = time.perf_counter()
    th = threading.Thread(target=work, name=f"dualweld-case-{case_id}", daemon=True)
    th.start()
    th.join(timeout_s)
    out: dict[str, Any] = {"id": case_id, "worker": worker,
                           "wall_s": time.perf_counter() - t0}
    if th.is_alive():
        out.update(error=f"timeout: the case ran longer than {timeout_s:g} s", hung=True)
        return out
    out.update(box)
    return out
