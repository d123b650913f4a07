"""The main job for the robot + positioner cell: scene -> model -> CLIK plan -> simulate ->
check -> report / plots / MP4, with eq. (13) (the paper's law) integrated beside it."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from .checks.evaluate import PassData, evaluate, seam_errors
from .kinematics.clik.paper_law import paper_law
from .kinematics.clik.results import ClikResult
from .pipeline import (PartialPlan, RunResult, joints_table, render_video, simulate_pass,
                       stage_junit, write_failed_plan, write_junit)
from .planning.positioner_pass import HelixPlan, helix_of, plan_helix_pass, workpiece_parts
from .report.atomic import StagedOutput
from .report.summary import build_report, write_report
from .report.tables import write_joint_table, write_seam_table
from .robots import fdv8
from .scene_positioner import PositionerScene
from .sim.positioner_cell import (MeshParts, PositionerCellSpec, TubeWorkpiece, build_spec,
                                  joint_names)
from .sim.simulate import joint_qpos_index


def _stderr(msg: str) -> None:
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


def build_cell_model(scene: PositionerScene, parts: tuple | None = None
                     ) -> tuple[mujoco.MjSpec, mujoco.MjModel]:
    """The MuJoCo model of the scene's cell (``parts``: the mesh workpiece, placed in W)."""
    if scene.workpiece_type == "mesh":
        parts = workpiece_parts(scene) if parts is None else parts
        wp = MeshParts(parts, tuple(f.stem for f in scene.part_files))
    else:
        wp = TubeWorkpiece(radius=scene.workpiece_radius, length=scene.workpiece_length,
                           wall=scene.workpiece_wall)
    spec = build_spec(PositionerCellSpec(workpiece=wp, timestep=scene.timestep,
                                         positioner=scene.positioner))
    return spec, spec.compile()


def paper_law_errors(scene: PositionerScene, cell, q_start: np.ndarray) -> ClikResult:
    """Eq. (13) as published over the paper's helix timing (0 .. duration, constant speed)."""
    return paper_law(cell, q_start, helix_of(scene), kp=scene.paper_kp, dt=scene.paper_dt)


def run_positioner(scene: PositionerScene, out_dir: Path, video: bool | None = None,
                   junit: Path | None = None, progress: bool = True,
                   plots: bool | None = None) -> RunResult:
    """Run the scene's pass end to end and write every output into ``out_dir``."""
    timings: dict[str, float] = {}
    say = _stderr if progress else (lambda m: None)
    cell = fdv8.make_cell(scene.torch_tilt, scene.positioner)
    names = joint_names(scene.positioner)
    joints = joints_table(names, cell.lower, cell.upper, cell.max_speed)
    t0 = time.perf_counter()
    parts = workpiece_parts(scene) if scene.workpiece_type == "mesh" else None
    spec, model = build_cell_model(scene, parts)
    timings["model_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    plan = plan_helix_pass(scene, cell, parts)
    timings["plan_s"] = time.perf_counter() - t0
    if plan.failure is not None:
        say(f"planning failed at {plan.failure.time:.2f} s: {plan.failure.detail}")
        partial = PartialPlan(plan.t, plan.q, names, cell.lower, cell.upper, cell.max_speed,
                              [(s.name, s.t0, s.t1) for s in plan.segments])
        return write_failed_plan(scene.name, scene.path.name, spec, plan.failure, joints,
                                 out_dir, junit, timings, partial,
                                 plots=scene.output.plots if plots is None else plots)
    say(f"planned {plan.t[-1]:.1f} s of motion ({len(plan.t)} samples, every one converged, "
        f"max {int(plan.iterations.max())} Newton iterations) in {timings['plan_s']:.2f} s")

    paper = None
    if scene.compare_paper_law and scene.seam is None:
        t0 = time.perf_counter()
        paper = paper_law_errors(scene, cell, plan.q_start)
        timings["paper_law_s"] = time.perf_counter() - t0
        say(f"eq. (13) at {scene.paper_dt * 1e3:g} ms, Kp = {scene.paper_kp:g}: max path error "
            f"{paper.max_path_error:.3e} m ({timings['paper_law_s']:.2f} s)")

    sim, q_sim, geo_plan, geo_sim = simulate_pass(model, names, plan.t, plan.q, timings, say)
    qidx = joint_qpos_index(model, names)
    t0 = time.perf_counter()
    pd = PassData(t=plan.t, q_plan=plan.q, q_sim=q_sim, geo_plan=geo_plan, geo_sim=geo_sim,
                  weld_index=plan.weld_index, seam_p=plan.seam_p, seam_t=plan.seam_t,
                  seam_n=plan.seam_n, T_S_T1=plan.T_S_T1, lower=cell.lower, upper=cell.upper,
                  vmax=cell.max_speed, amax=scene.max_accel)
    checks, metrics = evaluate(pd, scene.limits, sim.contacts, sim.warnings, None)
    tw, dev_p, _, _ = seam_errors(geo_plan, pd)
    metrics["max_path_error_m"] = float(dev_p.max())
    if paper is not None:
        metrics["paper_law_max_path_error_m"] = paper.max_path_error
        metrics["paper_law"] = {"kp": scene.paper_kp, "dt_s": scene.paper_dt,
                                "integrator": "euler",
                                "max_downhand_deviation_deg":
                                    float(np.rad2deg(paper.max_downhand_deviation)),
                                "max_axis_error_deg": float(np.rad2deg(paper.max_axis_error))}
    metrics["positioner_turn_deg"] = [float(v) for v in np.rad2deg(plan.q[-1, 6:] -
                                                                    plan.q[0, 6:])]
    metrics["max_newton_iterations"] = int(plan.iterations.max())
    timings["check_s"] = time.perf_counter() - t0

    extra = {"segments": [{"name": s.name, "t0": s.t0, "t1": s.t1, "welding": s.welding}
                          for s in plan.segments],
             "frames": {"T_B_P0": cell.positioner.chain.T_base.tolist()}}
    report = build_report(scene.name, checks, metrics, joints, extra)

    with StagedOutput(out_dir) as stage:
        write_joint_table(stage.path("trajectory.csv"), plan.t, plan.q, names)
        write_joint_table(stage.path("sim.csv"), plan.t, q_sim, names)
        write_seam_table(stage.path("seam.csv"), plan.seam_time, plan.seam_p, plan.seam_n,
                         plan.seam_t)
        stage.path("model.xml").write_text(spec.to_xml(), encoding="utf-8")
        if scene.output.plots if plots is None else plots:
            t0 = time.perf_counter()
            _plots(stage, plan, cell, scene, geo_sim, pd, paper)
            timings["plots_s"] = time.perf_counter() - t0
        do_video = scene.output.video if video is None else video
        if do_video:
            t0 = time.perf_counter()
            render_video(stage, model, plan, sim, qidx, checks, scene, progress)
            timings["video_s"] = time.perf_counter() - t0
        run_info = {"scene file": scene.path.name,
                    **{k: f"{v:.2f}" for k, v in timings.items()}}
        write_report(stage.stage, report, run_info)
        junit_elsewhere = stage_junit(stage, out_dir, junit, report)
        stage.commit()
    write_junit(junit_elsewhere, report)
    return RunResult(report=report, out_dir=out_dir, timings=timings)


def _plots(stage: StagedOutput, plan: HelixPlan, cell, scene: PositionerScene, geo_sim,
           pd: PassData, paper: ClikResult | None) -> None:
    """The paper's Figs. 4-10: desired path, joint motion and speed, positioner rotation, path
    error (both laws, log scale); and the downhand deviation."""
    from .render.plots import plot_joints, plot_series, plot_tool_paths

    segs = [(s.name, s.t0, s.t1) for s in plan.segments]
    names = joint_names(scene.positioner)
    label = "desired path in W (eq. 14)" if scene.seam is None else f"{scene.seam.kind} seam in W"
    plot_tool_paths({label: plan.seam_p},
                    stage.path("plots/desired_path.png"), "Desired path on the workpiece (W)")
    plot_joints(plan.t, plan.q[:, :6], names[:6], cell.lower[:6], cell.upper[:6],
                cell.max_speed[:6], stage.path("plots"), prefix="fdv8",
                title="FD-V8 robot, planned", amax=scene.max_accel[:6], segments=segs)
    plot_joints(plan.t, plan.q[:, 6:], names[6:], cell.lower[6:], cell.upper[6:],
                cell.max_speed[6:], stage.path("plots"), prefix="positioner",
                title="positioner rotation, planned", amax=scene.max_accel[6:], segments=segs)
    tw, dev_p, down_p, _ = seam_errors(pd.geo_plan, pd)
    _, dev_s, down_s, _ = seam_errors(geo_sim, pd)
    tau = plan.seam_tau
    series = {"ours, planned (converged every sample)": np.maximum(dev_p, 1e-18),
              "ours, simulated in MuJoCo": np.maximum(dev_s, 1e-18)}
    if paper is not None:
        label = (f"eq. (13), Kp = {scene.paper_kp:g}, Euler {scene.paper_dt * 1e3:g} ms "
                 "(paper timing)")
        series[label] = np.maximum(np.interp(tau, paper.t, paper.path_error), 1e-18)
    plot_series(tau, series, stage.path("plots/path_error.png"), "path error (m)",
                "Path error vs helix time t of eq. (14)" if scene.seam is None else
                "Path error vs arc length / weld speed", logy=True,
                limit=scene.limits.max_planned_seam_deviation)
    plot_series(tw, {"planned": np.rad2deg(down_p), "simulated": np.rad2deg(down_s)},
                stage.path("plots/downhand_deviation.png"), "deviation (deg)",
                "Seam normal vs vertical while welding", limit=np.rad2deg(
                    scene.limits.max_downhand_deviation))
