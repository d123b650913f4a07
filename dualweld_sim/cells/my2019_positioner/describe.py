"""What ``scene check`` prints of a robot + positioner scene (plain numbers: mm, deg, s)."""
from __future__ import annotations

import numpy as np

from ...planning.timing import weld_profile
from ...scenefile.describe import pose
from .scene import PositionerScene


def describe(sc: PositionerScene) -> dict:
    """Robot and positioner, frames, workpiece, seam with its length and sample count."""
    from .planner import geometry_seam, helix_of
    from ...seams.base import resample_arclength

    cell = sc.redundant_cell()
    if sc.seam is None:
        helix = helix_of(sc)
        speed = float(np.linalg.norm(helix.velocity(0.0)))
        length = speed * helix.duration
        seam = {"type": "helix (eq. 14)",
                "turns": abs(helix.omega) * helix.duration / (2 * np.pi)}
        workpiece = {"type": "tube", "radius_mm": sc.workpiece_radius * 1e3,
                     "length_mm": sc.workpiece_length * 1e3}
    else:
        speed = sc.seam.speed
        length = resample_arclength(geometry_seam(sc), s_query=np.array([0.0, 1e9])).length
        seam = {"type": sc.seam.kind, "closed": True,
                "start_deg": float(np.rad2deg(sc.seam.start))}
        workpiece = {"type": "mesh", "parts": [p.name for p in sc.parts.parts],
                     "scale": sc.parts.scale, "T_W_part": pose(sc.parts.T_u_part)}
    prof = weld_profile(length, speed, sc.ramp, sc.motion.dt)
    return {
        "robots": [_robot(sc, cell), {"name": sc.positioner, "joints": cell.positioner.n}],
        "frames": {"T_B_P0": pose(cell.positioner.chain.T_base),
                   "T_B_W_at_home": pose(cell.fk_work(sc.home))},
        "workpiece": workpiece,
        "seam": {**seam, "length_mm": length * 1e3, "speed_mm_s": speed * 1e3,
                 "weld_samples": len(prof.t), "weld_time_s": float(prof.t[-1]),
                 "sample_step_s": sc.motion.dt},
    }


def _robot(sc: PositionerScene, cell) -> dict:
    """The welding robot: the FD-V8 with its torch tilt, or the scene's arm (model or file,
    links, its own IK, used for the start seeds) with its torch on the flange."""
    clik = "closed-loop (converged 5-D damped Newton, redundant with the positioner)"
    if sc.robot_source is None:
        return {"name": sc.robot, "joints": cell.robot.n, "ik": clik,
                "torch_tilt_deg": float(np.rad2deg(sc.torch_tilt))}
    info = sc.robot_source.describe()
    arm_ik = info.pop("ik")
    return {"name": "robot", **info, "joints": cell.robot.n,
            "ik": f"{clik}; start seeds from its own IK: {arm_ik}",
            "torch_T_flange_tip": pose(sc.torch_tool)}
