"""Everything a run writes into its output folder, once for every cell kind: the joint and seam
tables, ``model.xml``, the plots, the MP4, report.json / report.md and the JUnit XML; and the
same for a plan that failed (the report, the samples planned up to the failure, their plots).

All of it is staged and moved into DIR in one commit (``report.atomic``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from .planning.plan import Plan
from .report.atomic import StagedOutput
from .report.junit import junit_xml
from .report.summary import build_report, write_report
from .report.tables import write_joint_table, write_seam_table


@dataclass(frozen=True)
class OutputChoice:
    """What to write besides the report and the tables (None: as the scene's [output] says)
    and where the JUnit XML goes (None: nowhere)."""

    video: bool | None = None
    plots: bool | None = None
    junit: Path | None = None
    html: bool | None = None
    #: the MP4 as a quick preview (render.pass_video: small, 10 frames/s)
    preview: bool = False


@dataclass(frozen=True)
class RunRecord:
    """A run that was planned, simulated and checked: what the outputs are written from.
    ``scene`` is the cell's task (name, path, output), ``kind`` its cells.CellKind, ``joints``
    its cells.JointSet, ``q_sim`` (N, n) rad the simulated joints, ``qpos_sim`` (N, nq) the
    simulated MuJoCo state, ``pd`` the checks' PassData, ``analysis`` the cell's own results."""

    scene: Any
    kind: Any
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    joints: Any
    plan: Plan
    q_sim: np.ndarray
    qpos_sim: np.ndarray
    pd: Any
    checks: list
    report: dict
    analysis: Any
    timings: dict[str, float] = field(default_factory=dict)


def write_run(rec: RunRecord, out_dir: Path, choice: OutputChoice, progress: bool) -> list[Path]:
    """Stage every output of ``rec`` and commit them into ``out_dir``; adds ``plots_s`` and
    ``video_s`` and ``html_s`` to ``rec.timings``. Returns the files written."""
    sc, plan, names = rec.scene, rec.plan, rec.joints.names
    with StagedOutput(out_dir) as stage:
        write_joint_table(stage.path("trajectory.csv"), plan.t, plan.q, names)
        write_joint_table(stage.path("sim.csv"), plan.t, rec.q_sim, names)
        write_seam_table(stage.path("seam.csv"), plan.seam_time, plan.seam_p, plan.seam_n,
                         plan.seam_t)
        stage.path("model.xml").write_text(rec.spec.to_xml(), encoding="utf-8")
        if sc.output.html if choice.html is None else choice.html:
            from .view import write_pass_html

            t0 = time.perf_counter()
            write_pass_html(stage.path("pass.html"), rec)
            rec.timings["html_s"] = time.perf_counter() - t0
        from .program import write_run_outputs  # plan.json and program/ (issue 14)

        write_run_outputs(rec, stage)
        if (sc.output.plots if choice.plots is None else choice.plots) and len(plan.t) >= 3:
            from .render.pass_video import plot_plan_joints

            t0 = time.perf_counter()
            plot_plan_joints(plan, rec.joints, stage.path("plots"))
            rec.kind.plots(sc, plan, rec.pd, rec.analysis, stage)
            from .render.weave_plot import plot_weave  # plots/weave.png when the pass weaves

            plot_weave(rec.pd, stage.path("plots/weave.png"))
            rec.timings["plots_s"] = time.perf_counter() - t0
        if sc.output.video if choice.video is None else choice.video:
            from .render.pass_video import render_plan_video

            t0 = time.perf_counter()
            render_plan_video(stage.path("pass.mp4"), rec.model, plan, rec.qpos_sim,
                              {c.name: c.worst_time_s for c in rec.checks if not c.passed},
                              sc.name, sc.output, progress, robots=rec.joints.robots(),
                              preview=choice.preview)
            rec.timings["video_s"] = time.perf_counter() - t0
        run_info = {"scene file": sc.path.name, **rec.analysis.info,
                    **{k: f"{v:.2f}" for k, v in rec.timings.items()}}
        write_report(stage.stage, rec.report, run_info)
        if choice.junit is not None:  # committed with the outputs (StagedOutput.add_file)
            stage.add_file(choice.junit, junit_xml(rec.report))
        return stage.commit()


def write_failed_plan(scene: Any, spec: mujoco.MjSpec, plan: Plan, joints, out_dir: Path,
                      choice: OutputChoice, remedy_hints: dict | None = None,
                      model: mujoco.MjModel | None = None) -> dict:
    """Report a plan that could not be completed: the reach check fails with time and cause,
    with the likely remedy (``report.remedy``, the cell's ``remedy_hints``); the joints planned
    up to the failure go to trajectory.csv and, with plots, plots/; with ``model`` and the
    view on, pass.html shows the motion planned up to the failure (:func:`_failed_plan_page`).
    Returns the report."""
    from .checks.check import Check
    from .report.remedy import remedies, scene_arg

    f = plan.failure
    checks = [Check("reach", False, 1.0, 0.0, "failures", f.time,
                    f"{f.robot} {f.segment}: {f.detail}")]
    nan = float("nan")
    metrics = {k: nan for k in ("max_planned_seam_deviation_mm", "max_seam_deviation_mm",
                                "max_downhand_deviation_deg", "max_torch_angle_deviation_deg",
                                "max_joint_speed_ratio", "min_clearance_mm")}
    metrics["collisions"] = []
    report = build_report(scene.name, checks, metrics, joints.table(),
                          {"failure": f.as_dict()})
    report["remedies"] = remedies(report, scene_arg(scene.path), remedy_hints)
    with StagedOutput(out_dir) as stage:
        stage.path("model.xml").write_text(spec.to_xml(), encoding="utf-8")
        if len(plan.t) >= 2:
            write_joint_table(stage.path("trajectory.csv"), plan.t, plan.q, joints.names)
            if scene.output.plots if choice.plots is None else choice.plots:
                from .render.pass_video import plot_plan_joints

                plot_plan_joints(plan, joints, stage.path("plots"),
                                 title=f"planned up to the failure at {f.time:.2f} s")
            if model is not None and len(plan.t) >= 3 and \
                    (scene.output.html if choice.html is None else choice.html):
                _failed_plan_page(stage.path("pass.html"), scene, spec, model, plan, joints,
                                  checks, report)
        write_report(stage.stage, report, {"scene file": scene.path.name})
        if choice.junit is not None:
            stage.add_file(choice.junit, junit_xml(report))
        stage.commit()
    return report


def _failed_plan_page(path: Path, scene: Any, spec: mujoco.MjSpec, model: mujoco.MjModel,
                      plan: Plan, joints, checks: list, report: dict) -> None:
    """pass.html of a failed plan: the joints planned up to the failure, shown kinematically
    (nothing was simulated: the page's qpos are the planned joints on the model's qpos0), the
    reach check red from the failure's time on. Needs 3 samples (the page's per-sample checks
    take second differences); a plan that stopped at its first sample gets no page."""
    from .checks.evaluate import pass_data
    from .checks.geometry import evaluate_samples
    from .sim.simulate import joint_qpos_index
    from .view import write_pass_html

    qidx = joint_qpos_index(model, joints.names)
    qpos = np.tile(model.qpos0, (len(plan.t), 1))
    qpos[:, qidx] = plan.q
    geo = evaluate_samples(model, qidx, plan.q)
    pd = pass_data(plan, joints, plan.q, geo, geo)
    rec = RunRecord(scene=scene, kind=None, spec=spec, model=model, joints=joints, plan=plan,
                    q_sim=plan.q, qpos_sim=qpos, pd=pd, checks=checks, report=report,
                    analysis=None)
    write_pass_html(path, rec)
