"""The main job: scene -> cell model + seam -> plan -> simulate -> check -> report / plots / MP4.

Data flows one way; every output lands in the output folder atomically (see report.atomic).
"""
from __future__ import annotations

import logging
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from . import robots
from .checks.evaluate import PassData, evaluate, seam_errors
from .checks.geometry import ClearanceProbe, evaluate_samples, geom_groups, pair_category
from .planning.zhang_pass import PassPlan, plan_pass
from .report.atomic import StagedOutput, write_text_atomic
from .report.junit import junit_xml
from .report.summary import build_report, write_report
from .report.tables import write_joint_table, write_seam_table
from .scene import Scene
from .sim.simulate import joint_qpos_index, simulate

log = logging.getLogger(__name__)

JOINT_NAMES = [f"{r}/joint{i}" for r in ("r1", "r2") for i in range(1, 7)]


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


def build_cell_model(scene: Scene) -> tuple[mujoco.MjSpec, mujoco.MjModel]:
    """The MuJoCo model of the scene's cell."""
    from .sim.zhang_cell import BentPipe, ZhangCellSpec, build_spec

    extra: dict
    if scene.parts is not None:  # a mesh workpiece replaces the bent pipe in body "pipe"
        from .seams.from_scene import load_parts

        meshes = scene.parts.meshes or tuple(load_parts(scene.parts))
        extra = {"parts": tuple((f"part{k}_{p.stem}".replace("/", "_"), m) for k, (p, m)
                                in enumerate(zip(scene.parts.parts, meshes))),
                 "grip_diameter": scene.parts.grip_diameter, "part_wall": scene.parts.wall,
                 "weld_view": scene.weld.spot}
    else:
        extra = {"pipe": BentPipe(bend_radius=scene.pipe.bend_radius,
                                  diameter=scene.pipe.diameter, wall=scene.pipe.wall,
                                  mitre_angles=tuple(scene.pipe.mitre_angles),
                                  straight_length=scene.pipe.straight_length)}
    cell = ZhangCellSpec(T_R1_R2=scene.T_R1_R2, T_E1_T1=scene.T_E1_T1, T_E2_T2=scene.T_E2_T2,
                         T_T2_u=scene.T_T2_u, floor_z=scene.floor_z,
                         pedestal_height=scene.pedestal_height, **extra)
    spec = build_spec(cell)
    spec.option.timestep = scene.timestep
    return spec, spec.compile()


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
    with ThreadPoolExecutor(max_workers=2) as pool:
        geo = tuple(pool.map(lambda qq: evaluate_samples(model, qidx, qq), (q, q_sim)))
    timings["geometry_s"] = time.perf_counter() - t0
    return sim, q_sim, geo[0], geo[1]


def joints_table(names: list[str], lower: np.ndarray, upper: np.ndarray,
                 max_speed: np.ndarray) -> list[dict]:
    """report.json's ``joints``: name, robot (the name's prefix), index and limits (deg, deg/s)."""
    out = []
    for k, name in enumerate(names):
        robot, j = name.split("/")
        out.append({"name": name, "robot": robot, "index": int(j.removeprefix("joint")),
                    "lower_deg": float(np.rad2deg(lower[k])),
                    "upper_deg": float(np.rad2deg(upper[k])),
                    "max_speed_deg_s": float(np.rad2deg(max_speed[k]))})
    return out


def _arm_joints(arm) -> list[dict]:
    lim = arm.limits
    return joints_table(JOINT_NAMES, np.tile(lim.lower, 2), np.tile(lim.upper, 2),
                        np.tile(lim.max_speed, 2))


def run(scene: Scene, out_dir: Path, video: bool | None = None, junit: Path | None = None,
        progress: bool = True, plots: bool | None = None) -> RunResult:
    """Run the scene's pass end to end and write every output into ``out_dir``; ``video`` and
    ``plots`` override the scene's ``[output]`` (None: as the scene says)."""
    from .scene_positioner import PositionerScene

    if isinstance(scene, PositionerScene):
        from .pipeline_positioner import run_positioner

        return run_positioner(scene, out_dir, video=video, junit=junit, progress=progress,
                              plots=plots)
    timings: dict[str, float] = {}
    say = _stderr if progress else (lambda m: None)
    arm = robots.get(scene.robot_model)
    t0 = time.perf_counter()
    spec, model = build_cell_model(scene)
    timings["model_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    qidx = joint_qpos_index(model, JOINT_NAMES)
    plan = plan_pass(scene, arm, clearance=ClearanceProbe(model, qidx))
    timings["plan_s"] = time.perf_counter() - t0
    if plan.failure is None:
        say(f"planned {plan.t[-1]:.1f} s of motion ({len(plan.t)} samples) in "
            f"{timings['plan_s']:.2f} s")
    else:
        say(f"planning failed at {plan.failure.time:.2f} s: {plan.failure.detail}")

    if plan.failure is not None:
        partial = None
        if len(plan.t) >= 2:
            lim = arm.limits
            partial = PartialPlan(plan.t, plan.q, JOINT_NAMES, np.tile(lim.lower, 2),
                                  np.tile(lim.upper, 2), np.tile(lim.max_speed, 2),
                                  [(s.name, s.t0, s.t1) for s in plan.segments])
        return write_failed_plan(scene.name, scene.path.name, spec, plan.failure,
                                 _arm_joints(arm), out_dir, junit, timings, partial,
                                 plots=scene.output.plots if plots is None else plots)

    sim, q_sim, geo_plan, geo_sim = simulate_pass(model, JOINT_NAMES, plan.t, plan.q,
                                                  timings, say)
    t0 = time.perf_counter()
    lim = arm.limits
    pd = PassData(t=plan.t, q_plan=plan.q, q_sim=q_sim, geo_plan=geo_plan, geo_sim=geo_sim,
                  weld_index=plan.weld_index, seam_p=plan.seam_p, seam_t=plan.seam_t,
                  seam_n=plan.seam_n, T_S_T1=plan.torch_angles.T_S_T1(),
                  lower=np.tile(lim.lower, 2), upper=np.tile(lim.upper, 2),
                  vmax=np.tile(lim.max_speed, 2), amax=np.tile(scene.motion.max_accel, 2))
    checks, metrics = evaluate(pd, scene.limits, sim.contacts, sim.warnings, plan.failure)
    timings["check_s"] = time.perf_counter() - t0

    extra = {
        "segments": [{"name": s.name, "t0": s.t0, "t1": s.t1, "welding": s.welding}
                     for s in plan.segments],
        "frames": {"T_R1_R2": scene.T_R1_R2.tolist(), "T_R1_R2_source": scene.T_R1_R2_source,
                   "T_R1_T1_weld": plan.T_R1_T1.tolist()},
    }
    if plan.failure is not None:
        f = plan.failure
        extra["failure"] = {"time_s": f.time, "segment": f.segment, "cause": f.cause,
                            "robot": f.robot, "detail": f.detail}
    report = build_report(scene.name, checks, metrics, _arm_joints(arm), extra)

    with StagedOutput(out_dir) as stage:
        write_joint_table(stage.path("trajectory.csv"), plan.t, plan.q, JOINT_NAMES)
        write_joint_table(stage.path("sim.csv"), plan.t, q_sim, JOINT_NAMES)
        write_seam_table(stage.path("seam.csv"), plan.seam_time, plan.seam_p, plan.seam_n,
                         plan.seam_t)
        stage.path("model.xml").write_text(spec.to_xml(), encoding="utf-8")
        if scene.output.plots if plots is None else plots:
            t0 = time.perf_counter()
            _plots(stage, plan, arm, scene, geo_sim, pd)
            timings["plots_s"] = time.perf_counter() - t0
        do_video = scene.output.video if video is None else video
        if do_video and plan.failure is None:
            t0 = time.perf_counter()
            render_video(stage, model, plan, sim, qidx, checks, scene, progress)
            timings["video_s"] = time.perf_counter() - t0
        run_info = {"scene file": scene.path.name,
                    "T_R1_R2": scene.T_R1_R2_source,
                    **{k: f"{v:.2f}" for k, v in timings.items()}}
        write_report(stage.stage, report, run_info)
        junit_elsewhere = stage_junit(stage, out_dir, junit, report)
        stage_files = stage.commit()
    write_junit(junit_elsewhere, report)
    log.info("wrote %d files into %s", len(stage_files), out_dir)
    return RunResult(report=report, out_dir=out_dir, timings=timings)


@dataclass(frozen=True)
class PartialPlan:
    """The samples planned before a failure: times (N,) s, joints (N, n) rad, their names and
    limits (rad, rad/s), and the segments so far as (name, t0, t1)."""

    t: np.ndarray
    q: np.ndarray
    names: list[str]
    lower: np.ndarray
    upper: np.ndarray
    max_speed: np.ndarray
    segments: list[tuple[str, float, float]]


def write_failed_plan(scene_name: str, scene_file: str, spec, failure, joints: list[dict],
                      out_dir: Path, junit: Path | None, timings: dict[str, float],
                      partial: PartialPlan | None = None, plots: bool = True) -> RunResult:
    """Report a plan that could not be completed: the reach check fails with time and cause;
    the joints planned up to the failure (``partial``) go to trajectory.csv and, with
    ``plots``, plots/."""
    from .checks.check import Check

    f = failure
    checks = [Check("reach", False, 1.0, 0.0, "failures", f.time,
                    f"{f.robot} {f.segment}: {f.detail}")]
    nan = float("nan")
    metrics = {k: nan for k in ("max_planned_seam_deviation_mm", "max_seam_deviation_mm",
                                "max_downhand_deviation_deg", "max_torch_angle_deviation_deg",
                                "max_joint_speed_ratio", "min_clearance_mm")}
    metrics["collisions"] = []
    extra = {"failure": {"time_s": f.time, "segment": f.segment, "cause": f.cause,
                         "robot": f.robot, "detail": f.detail}}
    report = build_report(scene_name, checks, metrics, joints, extra)
    with StagedOutput(out_dir) as stage:
        stage.path("model.xml").write_text(spec.to_xml(), encoding="utf-8")
        if partial is not None and len(partial.t) >= 2:
            write_joint_table(stage.path("trajectory.csv"), partial.t, partial.q, partial.names)
        if partial is not None and len(partial.t) >= 2 and plots:
            from .render.plots import plot_joints

            robots = sorted({n.split("/")[0] for n in partial.names},
                            key=[n.split("/")[0] for n in partial.names].index)
            for robot in robots:
                cols = [k for k, n in enumerate(partial.names) if n.startswith(robot + "/")]
                plot_joints(partial.t, partial.q[:, cols], [partial.names[k] for k in cols],
                            partial.lower[cols], partial.upper[cols], partial.max_speed[cols],
                            stage.path("plots"), prefix=robot,
                            title=f"{robot}, planned up to the failure at {failure.time:.2f} s",
                            segments=partial.segments)
        write_report(stage.stage, report, {"scene file": scene_file})
        junit_elsewhere = stage_junit(stage, out_dir, junit, report)
        stage.commit()
    write_junit(junit_elsewhere, report)
    return RunResult(report=report, out_dir=out_dir, timings=timings)


def stage_junit(stage: StagedOutput, out_dir: Path, junit: Path | None, report: dict
                ) -> Path | None:
    """--junit: committed with the outputs (see StagedOutput.add_file); returns None (nothing
    left for :func:`write_junit`)."""
    if junit is not None:
        stage.add_file(Path(junit), junit_xml(report))
    return None


def write_junit(path: Path | None, report: dict) -> None:
    """Write the JUnit XML outside the output folder (temporary file, then rename)."""
    if path is not None:
        write_text_atomic(path, junit_xml(report))


def _plots(stage: StagedOutput, plan: PassPlan, arm, scene: Scene, geo_sim,
           pd: PassData) -> None:
    from .render.plots import plot_joints, plot_series, plot_tool_paths

    if plan.failure is not None or len(plan.t) < 3:
        return
    segs = [(s.name, s.t0, s.t1) for s in plan.segments]
    lim = arm.limits
    for k, robot in enumerate(("r1", "r2")):
        cols = slice(6 * k, 6 * k + 6)
        plot_joints(plan.t, plan.q[:, cols], [f"{robot}/joint{i}" for i in range(1, 7)],
                    lim.lower, lim.upper, lim.max_speed, stage.path("plots"), prefix=robot,
                    title=f"{robot} ({'torch' if k == 0 else 'part'} robot), planned",
                    amax=scene.motion.max_accel, segments=segs)
    # tool-end paths (Fig. 14): torch tip in R1 and the gripper tool point, in mm
    plot_tool_paths({"torch tip (r1)": geo_sim.tip * 1e3,
                     "work frame u (r2)": geo_sim.T_u[:, :3, 3] * 1e3},
                    stage.path("plots/tool_paths.png"), "Tool-end paths in R1 (simulated)")
    tw, dev, _, _ = seam_errors(geo_sim, pd)
    plot_series(tw, {"simulated torch tip to seam": np.maximum(dev * 1e3, 1e-9)},
                stage.path("plots/seam_deviation.png"), "deviation (mm)",
                "Seam deviation while welding", logy=True,
                limit=scene.limits.max_seam_deviation * 1e3)


def render_video(stage: StagedOutput, model, plan, sim, qidx, checks, scene,
           progress: bool) -> None:
    from .render.video import VideoSettings, default_progress, render_pass

    fps = scene.output.fps
    times = np.arange(0.0, plan.t[-1] + 1e-9, 1.0 / fps)
    rows = np.clip(np.searchsorted(plan.t, times), 0, len(plan.t) - 1)
    qpos = sim.qpos[rows]
    # bead: seam points laid so far (welding samples up to this time)
    w = plan.weld_index
    laid = np.maximum.accumulate(np.where(w >= 0, w + 1, 0))
    bead_count = laid[rows]
    failing = {c.name for c in checks if not c.passed}
    seg_of = np.full(len(plan.t), "", dtype=object)
    for s in plan.segments:
        seg_of[s.i0:s.i1 + 1] = s.name
    overlay = []
    ok = []
    for f, i in enumerate(rows):
        lines = [f"{scene.name}   t = {times[f]:6.2f} s   {seg_of[i]}",
                 "checks: all passing" if not failing else
                 "checks failing: " + ", ".join(sorted(failing))[:80]]
        overlay.append(lines)
        ok.append(not failing)
    settings = VideoSettings(width=scene.output.width, height=scene.output.height, fps=fps)
    cb = default_progress(len(times)) if progress else None
    render_pass(model, times, qpos, stage.path("pass.mp4"), bead_site="work_frame",
                bead_points=plan.seam_p, bead_normals=plan.seam_n, bead_count=bead_count,
                overlay=overlay, overlay_ok=ok, settings=settings, progress=cb)
