"""A grid or Monte Carlo sweep end to end: resolve the cases, write their scenes, run the ones
not already done (cached by id under ``cases/``), then results.csv, summary.md and plots.

``DIR/cases/<id>/scene.toml`` is written before a case runs, ``result.json`` (report, timings,
worker, or the error) and ``report.json`` when it finishes (each by an atomic rename): a sweep
interrupted at any point resumes from the cases whose result.json is there.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from collections.abc import Callable
from typing import Any

from . import cases as cases_mod
from . import engine, results
from .spec import SweepSpec


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def case_dir(out: Path, case_id: str) -> Path:
    return out / "cases" / case_id


def cached(out: Path, case_id: str) -> dict | None:
    """The stored result of a case, or None when it has not finished."""
    p = case_dir(out, case_id) / "result.json"
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def store(out: Path, case_id: str, res: dict) -> None:
    d = case_dir(out, case_id)
    d.mkdir(parents=True, exist_ok=True)
    if "report" in res:
        write_atomic(d / "report.json", json.dumps(res["report"], indent=2) + "\n")
    # key order kept: results.csv takes its columns in the order of the reports' metrics
    write_atomic(d / "result.json", json.dumps(res, indent=1, default=str))


def write_scene(out: Path, case: cases_mod.Case) -> Path:
    d = case_dir(out, case.id)
    d.mkdir(parents=True, exist_ok=True)
    p = d / "scene.toml"
    if not p.is_file() or p.read_text(encoding="utf-8") != case.text:
        write_atomic(p, case.text)
    return p


def run_cases(c: Any, out: Path, todo: list[cases_mod.Case], timeout_s: float,
              label: str = "sweep",
              on_done: Callable[[dict[str, dict]], None] | None = None,
              priority: int = 0) -> dict[str, dict]:
    """Run the cases not cached yet; every case's result by id. ``on_done(done)`` is called
    with the results so far (by id) once the cached ones are read and after every case;
    ``priority`` puts the cases ahead of (> 0) other work on the cluster."""
    done: dict[str, dict] = {}
    fresh: list[cases_mod.Case] = []
    seen: set[str] = set()
    for case in todo:
        if case.id in seen:   # the same scene twice (a grid with repeated values): run once
            continue
        seen.add(case.id)
        write_scene(out, case)
        r = cached(out, case.id)
        if r is not None:
            done[case.id] = r
        else:
            fresh.append(case)
    n_failed = sum(_failed(r) for r in done.values())
    prog = engine.Progress(len(done) + len(fresh), cached=len(done), label=label,
                           cached_failed=n_failed)
    if done:
        sys.stderr.write(f"{label}: {len(done)} cases already done in {out / 'cases'} "
                         f"({n_failed} failed)\n")
    if on_done is not None:
        on_done(done)

    def on_result(case_id: str, res: dict) -> None:
        store(out, case_id, res)
        done[case_id] = res
        if on_done is not None:
            on_done(done)

    from .worker import run_case

    engine.run_tasks(c, run_case, [(f.id, (f.id, f.text, timeout_s)) for f in fresh],
                     on_result, prog, failed=_failed, priority=priority)
    return done


def _failed(res: dict) -> bool:
    return "error" in res or not res.get("report", {}).get("passed", False)


def run_sweep(spec: SweepSpec, out: Path, scheduler: str | None, workers: int | None) -> int:
    """Grid / Monte Carlo: exit 0 when every case passed, 1 otherwise."""
    t0 = time.perf_counter()
    all_cases = cases_mod.resolve(spec)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "sweep.toml", spec.path.read_text(encoding="utf-8"))
    with engine.client(scheduler, workers) as c:
        nw = engine.n_workers(c)
        sys.stderr.write(f"sweep: {len(all_cases)} cases of {spec.scene} ({spec.kind}) on "
                         f"{nw} worker{'s' if nw != 1 else ''} ({c.scheduler.address})\n")
        csv_out = results.CsvWriter(out / "results.csv", all_cases)
        try:
            run_cases(c, out, all_cases, spec.timeout_s, on_done=csv_out.update)
        finally:   # interrupted too: the rows of every case that finished
            rows = csv_out.flush()
    vcols = list(results.value_columns(all_cases[0].values)) if all_cases else []
    s = results.summarize(rows, vcols)
    plots = results.write_plots(out, rows, s)
    head = [f"- base scene: `{spec.scene}`; kind {spec.kind}; seed {spec.seed}; "
            f"{len(all_cases)} cases",
            "- varied: " + (", ".join(f"`{v.key}` {v.mode} {json.dumps(v.params)}"
                                      for v in spec.vary) or "nothing"),
            f"- sweep file: `{spec.path.name}`; wall time {time.perf_counter() - t0:.0f} s "
            f"on {nw} workers"]
    s = results.write_summary(out, f"Sweep {spec.path.stem}", head, rows, vcols, plots)
    lo, hi = s["wilson95"]
    sys.stdout.write(f"{spec.path.stem}: {s['passed']}/{s['cases']} passed ({s['pass_rate']:.1%},"
                     f" 95% interval {lo:.1%} .. {hi:.1%}); {s['errors']} errors"
                     + (f"; failing checks: " + ", ".join(f"{k} {v}" for k, v in
                                                          s["failing_checks"].items())
                        if s["failing_checks"] else "")
                     + f"\n  results in {out / 'results.csv'}, {out / 'summary.md'}\n")
    return 0 if s["passed"] == s["cases"] else 1
