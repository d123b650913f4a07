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
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from . import cells
from .checks.evaluate import PassData, evaluate
from .checks.geometry import evaluate_samples, geom_groups, pair_category
from .planning.plan import Plan
from .outputs import OutputChoice, RunRecord, write_failed_plan, write_run
from .report.summary import build_report
from .sim.simulate import joint_qpos_index, simulate
from .threads import max_threads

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


def simulate_pass(model: mujoco.MjModel, names: list[str], t: np.ndarray, q: np.ndarray,
                  timings: dict[str, float], say) -> tuple:
    """Simulate a planned pass (collisions by clearance category) and measure the geometry of
    the planned and the simulated joints: (SimResult, q_sim (N, n), geometry planned,
    geometry simulated). Adds ``sim_s`` and ``geometry_s`` to ``timings``."""
    groups = geom_groups(model)

    def is_collision(g1: int, g2: int) -> bool:
        return pair_category(groups[g1], groups[g2]) is not None

    t0 = time.perf_counter()
    sim = simulate(model, names, t, q, collision_filter=is_collision)
    timings["sim_s"] = time.perf_counter() - t0
    say(f"simulated {t[-1]:.1f} s in {timings['sim_s']:.2f} s "
        f"({sim.steps} steps of {model.opt.timestep * 1e3:.1f} ms)")
    t0 = time.perf_counter()
    qidx = joint_qpos_index(model, names)
    q_sim = sim.qpos[:, qidx]
    # planned and simulated joints in two threads (MuJoCo's collision calls drop the GIL):
    # 0.49 -> 0.30 s for seam 2 on 2 cores; each thread has its own MjData
    with ThreadPoolExecutor(max_workers=max_threads(2)) as pool:
        geo = tuple(pool.map(lambda qq: evaluate_samples(model, qidx, qq), (q, q_sim)))
    timings["geometry_s"] = time.perf_counter() - t0
    return sim, q_sim, geo[0], geo[1]


def pass_data(plan: Plan, joints: cells.JointSet, q_sim: np.ndarray, geo_plan, geo_sim
              ) -> PassData:
    """What the checks read of a planned and simulated pass."""
    return PassData(t=plan.t, q_plan=plan.q, q_sim=q_sim, geo_plan=geo_plan, geo_sim=geo_sim,
                    weld_index=plan.weld_index, seam_p=plan.seam_p, seam_t=plan.seam_t,
                    seam_n=plan.seam_n, T_S_T1=plan.T_S_T1, lower=joints.lower,
                    upper=joints.upper, vmax=joints.max_speed, amax=joints.max_accel)


def run(scene: Any, out_dir: Path, video: bool | None = None, junit: Path | None = None,
        progress: bool = True, plots: bool | None = None) -> RunResult:
    """Run the scene's pass end to end and write every output into ``out_dir``; ``video`` and
    ``plots`` override the scene's ``[output]`` (None: as the scene says)."""
    kind = cells.get(scene.cell)
    choice = OutputChoice(video=video, plots=plots, junit=junit)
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
        report = write_failed_plan(scene, cm.spec, plan, joints, out_dir, choice)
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
                          for s in plan.segments], **analysis.sections}
    report = build_report(scene.name, checks, metrics, joints.table(), extra)
    rec = RunRecord(scene=scene, kind=kind, spec=cm.spec, model=cm.model, joints=joints,
                    plan=plan, q_sim=q_sim, qpos_sim=sim.qpos, pd=pd, checks=checks,
                    report=report, analysis=analysis, timings=timings)
    files = write_run(rec, out_dir, choice, progress)
    log.info("wrote %d files into %s", len(files), out_dir)
    return RunResult(report=report, out_dir=out_dir, timings=timings)
