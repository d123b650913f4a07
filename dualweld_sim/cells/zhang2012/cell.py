"""The two-robot cell of Zhang & Ouyang (2012) as a cell kind: r1 holds the torch, r2 grips
the part and carries the seam under it (non-master/slave, downhand)."""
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
from .scene import ZhangRead, ZhangScene

ROBOTS = ("r1", "r2")
JOINT_NAMES = [f"{r}/joint{i}" for r in ROBOTS for i in range(1, 7)]


class ZhangCell:
    """Two 6-DOF arms on pedestals, the torch on r1's flange, the part in r2's gripper."""

    name = scene_tables.CELL
    summary = "two 6-DOF arms, one holds the torch, one grips the part (Zhang & Ouyang 2012)"
    tables: Mapping[str, set[str]] = scene_tables.TABLES
    #: what report.remedy names for a failure (``{scene}``: the scene file)
    remedy_hints: Mapping[str, str] = {
        "placement": "search a placement of the part with `MUJOCO_GL=egl dualweld sweep "
                     "--search {scene} --out placement_search`: its best.toml is the scene "
                     "with the best placement verified by a full run",
        "floor": "raise the welding spot ([weld] spot_mm, z) or the robots ([robots] "
                 "floor_z_mm lower)",
    }

    def accelerations(self, r: SceneReader) -> tuple[int, list[float]]:
        return 6, scene_tables.DEFAULT_ACCEL_DEG_S2

    def read(self, r: SceneReader, env: Envelope) -> ZhangRead:
        return scene_tables.read(r, env)

    def resolve(self, read: ZhangRead) -> ZhangScene:
        return scene_tables.resolve(read)

    def model_files(self, task: ZhangScene) -> list[str]:
        # each robot's bundled model file (none for a URDF of the user's)
        return list(dict.fromkeys(task.robot1.bundled_files() + task.robot2.bundled_files()))

    def build_model(self, task: ZhangScene) -> CellModel:
        from .model import BentPipe, ZhangCellSpec, build_spec

        extra: dict
        if task.parts is not None:  # a mesh workpiece replaces the bent pipe in body "pipe"
            from ...seams.from_scene import load_parts

            meshes = task.parts.meshes or tuple(load_parts(task.parts))
            extra = {"parts": tuple((f"part{k}_{p.stem}".replace("/", "_"), m) for k, (p, m)
                                    in enumerate(zip(task.parts.parts, meshes))),
                     "grip_diameter": task.parts.grip_diameter, "part_wall": task.parts.wall,
                     "weld_view": task.weld.spot}
        else:
            pipe = task.pipe
            extra = {"pipe": BentPipe(bend_radius=pipe.bend_radius, diameter=pipe.diameter,
                                      wall=pipe.wall, mitre_angles=tuple(pipe.mitre_angles),
                                      straight_length=pipe.straight_length)}
        cell = ZhangCellSpec(T_R1_R2=task.T_R1_R2_true, T_E1_T1=task.T_E1_T1, T_E2_T2=task.T_E2_T2,
                             T_T2_u=task.T_T2_u, floor_z=task.floor_z,
                             pedestal_height=task.pedestal_height, **extra)
        spec = build_spec(cell, arms=(task.robot1.mjcf(), task.robot2.mjcf()))
        spec.option.timestep = task.timestep
        model = spec.compile()
        _check_arms(model, task)
        return CellModel(spec, model)

    def joints(self, task: ZhangScene) -> JointSet:
        l1, l2 = (a.limits for a in task.arms)
        return JointSet(JOINT_NAMES, np.concatenate([l1.lower, l2.lower]),
                        np.concatenate([l1.upper, l2.upper]),
                        np.concatenate([l1.max_speed, l2.max_speed]),
                        np.tile(task.motion.max_accel, 2),
                        roles={"r1": "torch robot", "r2": "part robot"})

    def plan(self, task: ZhangScene, model: mujoco.MjModel, say: Say) -> Plan:
        from ...checks.geometry import ClearanceProbe
        from .planner import plan_pass
        from ...sim.simulate import joint_qpos_index

        arm1, arm2 = task.arms
        probe = ClearanceProbe(model, joint_qpos_index(model, JOINT_NAMES))
        if task.passes:  # [[passes]]: each pass planned as one, joined by air moves
            from .planner.passes import plan_passes

            return plan_passes(task, arm1, probe, arm2,
                               lambda sc, ref: plan_pass(sc, arm1, clearance=probe, arm2=arm2,
                                                         r1_ref=ref))
        return plan_pass(task, arm1, clearance=probe, arm2=arm2)

    def analyse(self, task: ZhangScene, plan: Plan, pd: PassData, say: Say) -> Analysis:
        frames = {"T_R1_R2": task.T_R1_R2.tolist(), "T_R1_R2_source": task.T_R1_R2_source,
                  "T_R1_T1_weld": plan.detail.T_R1_T1.tolist()}
        if not np.allclose(task.T_R1_R2_error, np.eye(4), rtol=0.0, atol=1e-15):
            frames["T_R1_R2_error"] = task.T_R1_R2_error.tolist()  # planned with T_R1_R2,
            frames["T_R1_R2_true"] = task.T_R1_R2_true.tolist()    # simulated at the real base
        return Analysis(sections={"frames": frames}, info={"T_R1_R2": task.T_R1_R2_source})

    def plots(self, task: ZhangScene, plan: Plan, pd: PassData, analysis: Analysis,
              out: PlotTarget) -> None:
        """Tool-end paths (Fig. 14: the torch tip and the gripper's tool point in R1, mm) and
        the simulated seam deviation."""
        from ...render.plots import plot_series, plot_tool_paths

        geo_sim = pd.geo_sim
        plot_tool_paths({"torch tip (r1)": geo_sim.tip,  # m; the plot shows mm
                         "work frame u (r2)": geo_sim.T_u[:, :3, 3]},
                        out.path("plots/tool_paths.png"), "Tool-end paths in R1 (simulated)")
        tw, dev, _, _ = seam_errors(geo_sim, pd)
        plot_series(tw, {"simulated torch tip to seam": np.maximum(dev * 1e3, 1e-9)},
                    out.path("plots/seam_deviation.png"), "deviation (mm)",
                    "Seam deviation while welding", logy=True,
                    limit=task.limits.max_seam_deviation * 1e3)

    def describe(self, task: ZhangScene) -> dict:
        from .describe import describe

        return describe(task)

    def placement_problem(self, task: ZhangScene) -> str | None:
        """Why the scene's placement cannot plan, by kinematics alone (``scene check``), or
        None."""
        from .planner.feasibility import placement_problem

        return placement_problem(task)


def _check_arms(model: mujoco.MjModel, task: ZhangScene) -> None:
    """Each arm of the model is the scene's robot: its flange site against that robot's FK
    (R1 = world, R2 at its real base T_R1_R2_true); ModelMismatch (exit 3) otherwise."""
    from ...sim.flange_check import check_flange

    for k, (robot, T_base, src, arm) in enumerate(zip(
            ROBOTS, (np.eye(4), task.T_R1_R2_true), (task.robot1, task.robot2), task.arms)):
        check_flange(model, JOINT_NAMES[6 * k:6 * k + 6], f"{robot}/flange", arm.fk, T_base,
                     arm.limits.lower, arm.limits.upper, f"{robot} ({src.label})")


KIND = ZhangCell()
