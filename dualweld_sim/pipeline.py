"""The main job, the same for every cell kind: scene -> cell model -> plan -> simulate ->
check -> report / plots / MP4.

``run`` loops over the :class:`~dualweld_sim.cells.base.CellKind` hooks of the scene's cell
and never names a concrete cell. Data flows one way; every output lands in the output folder
atomically (``report.outputs``, ``report.atomic``).
"""
from __future__ import annotations

import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco

from . import cells
from .checks.evaluate import evaluate, pass_data
from .planning.cycle import cycle_time, schedule_report
from .outputs import OutputChoice, RunRecord, write_failed_plan, write_run
from .report.remedy import remedies, scene_arg
from .report.summary import build_report
from .report.weld_summary import weld_summary
from .sim.pass_run import simulate_pass

__all__ = ["RunResult", "build_cell_model", "pass_data", "run", "simulate_pass"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunResult:
    """Outcome of one run: the report dict, where it was written, timings (s)."""

    report: dict
    out_dir: Path
    timings: dict[str, float]

    @property
    def exit_code(self) -> int:
        return 0 if self.report["passed"] else 1


def _stderr(msg: str) -> None:
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


def build_cell_model(scene: Any) -> tuple[mujoco.MjSpec, mujoco.MjModel]:
    """The MuJoCo model of the scene's cell: (spec, compiled model)."""
    cm = cells.get(scene.cell).build_model(scene)
    return cm.spec, cm.model


def run(scene: Any, out_dir: Path, video: bool | None = None, junit: Path | None = None,
        progress: bool = True, plots: bool | None = None, html: bool | None = None,
        preview: bool = False) -> RunResult:
    """Run the scene's pass end to end and write every output into ``out_dir``; ``video``,
    ``plots`` and ``html`` override the scene's ``[output]`` (None: as the scene says);
    ``preview`` renders the MP4 small and at 10 frames/s."""
    kind = cells.get(scene.cell)
    choice = OutputChoice(video=video, plots=plots, junit=junit, html=html, preview=preview)
    timings: dict[str, float] = {}
    say = _stderr if progress else (lambda m: None)
    t0 = time.perf_counter()
    cm = kind.build_model(scene)
    joints = kind.joints(scene)
    timings["model_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    plan = kind.plan(scene, cm.model, say)
    timings["plan_s"] = time.perf_counter() - t0
    if plan.failure is not None:
        say(f"planning failed at {plan.failure.time:.2f} s: {plan.failure.detail}")
        report = write_failed_plan(scene, cm.spec, plan, joints, out_dir, choice,
                                   getattr(kind, "remedy_hints", {}),  # report.remedy
                                   model=cm.model)
        return RunResult(report=report, out_dir=out_dir, timings=timings)
    say(f"planned {plan.t[-1]:.1f} s of motion ({len(plan.t)} samples) in "
        f"{timings['plan_s']:.2f} s")

    sim, q_sim, geo_plan, geo_sim = simulate_pass(cm.model, joints.names, plan.t, plan.q,
                                                  timings, say)
    t0 = time.perf_counter()
    pd = pass_data(plan, joints, q_sim, geo_plan, geo_sim)
    checks, metrics = evaluate(pd, scene.limits, sim.contacts, sim.warnings, None)
    analysis = kind.analyse(scene, plan, pd, say)
    metrics.update(analysis.metrics)
    timings.update(analysis.timings)
    timings["check_s"] = time.perf_counter() - t0
    extra = {"segments": [{"name": s.name, "t0": s.t0, "t1": s.t1, "welding": s.welding}
                          for s in plan.segments], "cycle_time": cycle_time(plan),
             "weld_schedule": schedule_report(scene.schedule, plan),
             **analysis.sections}
    if plan.passes is not None:  # [[passes]]: each pass's offsets, angles and checks
        from .checks.pass_report import pass_report

        extra["passes"] = pass_report(pd, plan, scene.limits, sim.contacts, sim.warnings)
    report = build_report(scene.name, checks, metrics, joints.table(),
                          {"weld": weld_summary(plan), **extra})
    report["remedies"] = remedies(report, scene_arg(scene.path), getattr(kind, "remedy_hints", {}))
    rec = RunRecord(scene=scene, kind=kind, spec=cm.spec, model=cm.model, joints=joints,
                    plan=plan, q_sim=q_sim, qpos_sim=sim.qpos, pd=pd, checks=checks,
                    report=report, analysis=analysis, timings=timings)
    files = write_run(rec, out_dir, choice, progress)
    log.info("wrote %d files into %s", len(files), out_dir)
    return RunResult(report=report, out_dir=out_dir, timings=timings)
