"""The robot + positioner cell of My et al. as a cell kind: the FD-V8 and a rotary (or
tilt-rotate) positioner solved as one redundant chain by our converged CLIK, with the paper's
law, eq. (13), integrated beside it for the report."""
from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from ...checks.evaluate import PassData, seam_errors
from ...planning.plan import Plan
from ...scenefile.envelope import Envelope
from ...scenefile.reader import SceneReader
from ..base import Analysis, CellModel, JointSet, PlotTarget, Say
from . import scene as scene_tables
from .scene import PositionerRead, PositionerScene


class PositionerCell:
    """One welding robot and a positioner carrying the workpiece (joints ``fdv8/joint1..6``,
    ``positioner/joint1[, joint2]``)."""

    name = scene_tables.CELL
    summary = ("a welding robot and a rotary or tilt-rotate positioner as one redundant chain "
               "(My et al.)")
    tables: Mapping[str, set[str]] = scene_tables.TABLES
    #: what report.remedy names for a failure (``{scene}``: the scene file)
    remedy_hints: Mapping[str, str] = {
        "placement": "the part does not fit the robot's reach or the positioner's turn where "
                     "it is: change the start ([robots] robot_home_deg, positioner_home_deg), "
                     "the part's place on the table ([workpiece] part_xyz_mm) or its size "
                     "([workpiece] / [seam] radius_mm)",
        "table": "raise the part on the table ([workpiece] part_xyz_mm, its z) or approach "
                 "from higher ([weld] lift_mm)",
    }

    def accelerations(self, r: SceneReader) -> tuple[int, list[float]]:
        n_p = scene_tables.positioner_axes(r)
        return 6 + n_p, scene_tables.default_accel_deg_s2(n_p)

    def read(self, r: SceneReader, env: Envelope) -> PositionerRead:
        return scene_tables.read(r, env)

    def resolve(self, read: PositionerRead) -> PositionerScene:
        return scene_tables.resolve(read)

    def model_files(self, task: PositionerScene) -> list[str]:
        from .model import ARM_MODEL, POSITIONER_MODEL, TILT_ROTATE_MODEL

        arm = [ARM_MODEL] if task.robot_source is None else task.robot_source.bundled_files()
        return arm + [TILT_ROTATE_MODEL if task.positioner == "tilt_rotate_2axis"
                      else POSITIONER_MODEL]

    def build_model(self, task: PositionerScene) -> CellModel:
        from .planner import workpiece_parts
        from .model import (MeshParts, PositionerCellSpec, TubeWorkpiece,
                                            build_spec)

        if task.workpiece_type == "mesh":
            wp = MeshParts(workpiece_parts(task), tuple(f.stem for f in task.parts.parts))
        else:
            wp = TubeWorkpiece(radius=task.workpiece_radius, length=task.workpiece_length,
                               wall=task.workpiece_wall)
        arm = None if task.robot_source is None else task.robot_source.mjcf()
        spec = build_spec(PositionerCellSpec(workpiece=wp, timestep=task.timestep,
                                             positioner=task.positioner),
                          arm=arm, torch_tool=task.torch_tool)
        model = spec.compile()
        if task.robot_source is not None:
            _check_arm(model, task)
        return CellModel(spec, model)

    def joints(self, task: PositionerScene) -> JointSet:
        from .model import joint_names

        cell = task.redundant_cell()
        who = "FD-V8 robot" if task.robot_source is None else f"robot ({task.robot})"
        return JointSet(joint_names(task.positioner), cell.lower, cell.upper, cell.max_speed,
                        task.motion.max_accel,
                        roles={"fdv8": who, "positioner": "positioner rotation"})

    def plan(self, task: PositionerScene, model: mujoco.MjModel, say: Say) -> Plan:
        from .planner import plan_helix_pass

        cell = task.redundant_cell()
        parts = task.parts.meshes if task.parts is not None else None
        p = plan_helix_pass(task, cell, parts)
        if p.failure is None:
            say(f"every sample converged, max {int(p.detail.iterations.max())} Newton "
                "iterations")
        return p

    def analyse(self, task: PositionerScene, plan: Plan, pd: PassData, say: Say) -> Analysis:
        """Our law's path error, eq. (13) as published (helix scenes), the positioner's turn
        and the Newton iterations."""
        import time

        from .planner import helix_of

        cell = task.redundant_cell()
        metrics: dict = {}
        timings: dict[str, float] = {}
        _, dev_p, _, _ = seam_errors(pd.geo_plan, pd)
        metrics["max_path_error_m"] = float(dev_p.max())
        paper = None
        if task.compare_paper_law and task.seam is None:
            from ...kinematics.clik.paper_law import paper_law

            t0 = time.perf_counter()
            paper = paper_law(cell, plan.detail.q_start, helix_of(task), kp=task.paper_kp,
                                   dt=task.paper_dt)
            timings["paper_law_s"] = time.perf_counter() - t0
            say(f"eq. (13) at {task.paper_dt * 1e3:g} ms, Kp = {task.paper_kp:g}: max path "
                f"error {paper.max_path_error:.3e} m ({timings['paper_law_s']:.2f} s)")
            metrics["paper_law_max_path_error_m"] = paper.max_path_error
            metrics["paper_law"] = {"kp": task.paper_kp, "dt_s": task.paper_dt,
                                    "integrator": "euler",
                                    "max_downhand_deviation_deg":
                                        float(np.rad2deg(paper.max_downhand_deviation)),
                                    "max_axis_error_deg": float(np.rad2deg(paper.max_axis_error))}
        metrics["positioner_turn_deg"] = [float(v) for v in np.rad2deg(plan.q[-1, 6:] -
                                                                        plan.q[0, 6:])]
        metrics["max_newton_iterations"] = int(plan.detail.iterations.max())
        T_B_P0 = cell.positioner.chain.T_base
        return Analysis(metrics=metrics, sections={"frames": {"T_B_P0": T_B_P0.tolist()}},
                        timings=timings, plot_data=paper)

    def plots(self, task: PositionerScene, plan: Plan, pd: PassData, analysis: Analysis,
              out: PlotTarget) -> None:
        """The paper's Figs. 4 and 10: the desired path, the path error of both laws (log
        scale); and the downhand deviation."""
        from ...render.plots import plot_series, plot_tool_paths

        label = "desired path in W (eq. 14)" if task.seam is None else f"{task.seam.kind} seam in W"
        plot_tool_paths({label: plan.seam_p},
                        out.path("plots/desired_path.png"), "Desired path on the workpiece (W)")
        tw, dev_p, down_p, _ = seam_errors(pd.geo_plan, pd)
        _, dev_s, down_s, _ = seam_errors(pd.geo_sim, pd)
        tau = plan.detail.seam_tau
        series = {"ours, planned (converged every sample)": np.maximum(dev_p, 1e-18),
                  "ours, simulated in MuJoCo": np.maximum(dev_s, 1e-18)}
        paper = analysis.plot_data
        if paper is not None:
            label = (f"eq. (13), Kp = {task.paper_kp:g}, Euler {task.paper_dt * 1e3:g} ms "
                     "(paper timing)")
            series[label] = np.maximum(np.interp(tau, paper.t, paper.path_error), 1e-18)
        plot_series(tau, series, out.path("plots/path_error.png"), "path error (m)",
                    "Path error vs helix time t of eq. (14)" if task.seam is None else
                    "Path error vs arc length / weld speed", logy=True,
                    limit=task.limits.max_planned_seam_deviation)
        plot_series(tw, {"planned": np.rad2deg(down_p), "simulated": np.rad2deg(down_s)},
                    out.path("plots/downhand_deviation.png"), "deviation (deg)",
                    "Seam normal vs vertical while welding", limit=np.rad2deg(
                        task.limits.max_downhand_deviation))

    def describe(self, task: PositionerScene) -> dict:
        from .describe import describe

        return describe(task)


def _check_arm(model: mujoco.MjModel, task: PositionerScene) -> None:
    """The model's arm is the scene's robot: its flange site against the robot's FK (its base
    frame is B, the world); ModelMismatch (exit 3) otherwise."""
    from ...sim.flange_check import check_flange
    from .model import JOINT_NAMES

    arm = task.robot_source.load()
    check_flange(model, JOINT_NAMES[:6], "fdv8/flange", arm.fk, np.eye(4), arm.limits.lower,
                 arm.limits.upper, f"robot ({task.robot})")


KIND = PositionerCell()
