"""What ``scene check`` prints of a two-robot scene (plain numbers: mm, deg, s)."""
from __future__ import annotations

import numpy as np

from ...planning.timing import weld_profile
from ...scenefile.describe import pose
from .scene import ZhangScene


def describe(sc: ZhangScene) -> dict:
    """Robots and their IK, tools, frames, workpiece, seam arcs with lengths and sample
    counts, the welding spot."""
    from .planner import seam_model
    from ...seams.base import resample_arclength

    seam = seam_model(sc)
    arcs = []
    for a in sc.weld.arcs:
        length = resample_arclength(seam.arc(a), s_query=np.array([0.0, 1e9])).length
        prof = weld_profile(length, sc.weld.speed, sc.weld.ramp, sc.motion.dt)
        arcs.append({"arc": a, "length_mm": length * 1e3, "weld_samples": len(prof.t),
                     "weld_time_s": float(prof.t[-1])})
    if sc.parts is not None:
        workpiece = {"type": "mesh", "parts": [p.name for p in sc.parts.parts],
                     "scale": sc.parts.scale, "T_u_part": pose(sc.parts.T_u_part)}
        seam_info = {"type": sc.seam_spec.type, "pieces": len(sc.seam.pieces),
                     "length_mm": sc.seam.length * 1e3, "closed": sc.seam.closed}
    else:
        workpiece = {"type": "bent_pipe", "bend_radius_mm": sc.pipe.bend_radius * 1e3,
                     "diameter_mm": sc.pipe.diameter * 1e3,
                     "mitre_angles_deg": [round(float(np.rad2deg(m)), 6)
                                          for m in sc.pipe.mitre_angles]}
        seam_info = {"type": "mitre_oval", "mitre": sc.seam_index,
                     "alpha_deg": float(np.rad2deg(sc.seam_alpha))}
    out = {
        "robots": [{"name": name, "role": role, **src.describe(), "joints": src.load().n}
                   for name, role, src in (("r1", "torch", sc.robot1),
                                           ("r2", "part", sc.robot2))],
        "tools": {"torch_T_E1_T1": pose(sc.T_E1_T1), "gripper_T_E2_T2": pose(sc.T_E2_T2)},
        "frames": {"T_R1_R2": pose(sc.T_R1_R2), "T_R1_R2_source": sc.T_R1_R2_source,
                   "T_T2_u": pose(sc.T_T2_u)},
        "workpiece": workpiece,
        "seam": {**seam_info, "arcs": arcs, "speed_mm_s": sc.weld.speed * 1e3,
                 "sample_step_s": sc.motion.dt},
        "weld": {"spot_mm": [float(v) * 1e3 for v in sc.weld.spot],
                 "travel_yaw_deg": float(np.rad2deg(sc.weld.travel_yaw)),
                 "torch_roll_deg": float(np.rad2deg(sc.weld.torch_roll))},
    }
    if sc.passes:  # [[passes]]: each pass's offsets, angles, weave and speed as planned
        w = sc.weld
        out["passes"] = [
            {"name": p.name, "lateral_mm": p.lateral * 1e3, "vertical_mm": p.vertical * 1e3,
             "work_angle_deg": float(np.rad2deg(w.work_angle + p.work_shift)),
             "travel_angle_deg": float(np.rad2deg(w.travel_angle + p.travel_shift)),
             "weave": (p.weave if p.weave_given else w.weave) is not None,
             "speed_mm_s": (p.schedule.seam.speed or w.speed) * 1e3} for p in sc.passes]
    return out
