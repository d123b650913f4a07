"""``dualweld scene check SCENE [--json]``: validate a scene and print what it resolves to.

No planning and no simulation: the robots and their IK method, the tools, the frames, the
workpiece, the seam with its length and the number of weld samples, the output settings.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from . import scene_list_command


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("scene", help="inspect scene files",
                              description="Inspect scene files without running them.")
    sub = p.add_subparsers(dest="scene_command", metavar="ACTION")
    c = sub.add_parser("check", help="validate a scene and print what it resolves to",
                       description="Validate SCENE (exit 2 with one message if it is bad) and "
                                   "print its robots, tools, frames, workpiece and seam.")
    c.add_argument("scene", help="scene TOML file")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=check)
    scene_list_command.add_parser(sub)
    p.set_defaults(func=lambda args: (p.print_help(sys.stderr), 2)[1])


def _pose(T: np.ndarray) -> dict:
    """A 4x4 pose as xyz (mm) and the rotation matrix rounded for reading."""
    return {"xyz_mm": [round(float(v) * 1e3, 4) for v in T[:3, 3]],
            "R": [[round(float(v), 6) + 0.0 for v in row] for row in T[:3, :3]]}


def describe(sc) -> dict:
    """What a loaded scene resolves to (plain numbers: mm, deg, s)."""
    from .planning.timing import weld_profile
    from .scene_positioner import PositionerScene

    if isinstance(sc, PositionerScene):
        from .planning.positioner_pass import helix_of
        from .robots import fdv8

        cell = fdv8.make_cell(sc.torch_tilt, sc.positioner)
        if sc.seam is None:
            helix = helix_of(sc)
            speed = float(np.linalg.norm(helix.velocity(0.0)))
            length = speed * helix.duration
            seam = {"type": "helix (eq. 14)",
                    "turns": abs(helix.omega) * helix.duration / (2 * np.pi)}
            workpiece = {"type": "tube", "radius_mm": sc.workpiece_radius * 1e3,
                         "length_mm": sc.workpiece_length * 1e3}
        else:
            from .planning.positioner_pass import geometry_seam
            from .seams.base import resample_arclength

            speed = sc.seam.speed
            length = resample_arclength(geometry_seam(sc), s_query=np.array([0.0, 1e9])).length
            seam = {"type": sc.seam.kind, "closed": True}
            workpiece = {"type": "mesh", "parts": [p.name for p in sc.part_files],
                         "T_W_part": _pose(sc.T_W_part)}
        prof = weld_profile(length, speed, sc.ramp, sc.dt)
        return {
            "scene": sc.name, "cell": "my2019_positioner", "file": sc.path.name,
            "robots": [
                {"name": sc.robot, "joints": cell.robot.n, "ik": "closed-loop (converged "
                 "5-D damped Newton, redundant with the positioner)",
                 "torch_tilt_deg": float(np.rad2deg(sc.torch_tilt))},
                {"name": sc.positioner, "joints": cell.positioner.n}],
            "frames": {"T_B_P0": _pose(cell.positioner.chain.T_base),
                       "T_B_W_at_home": _pose(cell.fk_work(sc.home))},
            "workpiece": workpiece,
            "seam": {**seam, "length_mm": length * 1e3, "speed_mm_s": speed * 1e3,
                     "weld_samples": len(prof.t), "weld_time_s": float(prof.t[-1]),
                     "sample_step_s": sc.dt},
            "output": {"video": sc.output.video, "size": [sc.output.width, sc.output.height],
                       "fps": sc.output.fps, "plots": sc.output.plots},
        }
    from . import robots
    from .planning.zhang_pass import seam_model
    from .seams.base import resample_arclength

    arm = robots.get(sc.robot_model)
    seam = seam_model(sc)
    arcs = []
    for a in sc.weld.arcs:
        length = resample_arclength(seam.arc(a), s_query=np.array([0.0, 1e9])).length
        prof = weld_profile(length, sc.weld.speed, sc.weld.ramp, sc.motion.dt)
        arcs.append({"arc": a, "length_mm": length * 1e3, "weld_samples": len(prof.t),
                     "weld_time_s": float(prof.t[-1])})
    if sc.parts is not None:
        workpiece = {"type": "mesh", "parts": [p.name for p in sc.parts.parts],
                     "scale": sc.parts.scale, "T_u_part": _pose(sc.parts.T_u_part)}
        seam_info = {"type": sc.seam_spec.type, "pieces": len(sc.seam.pieces),
                     "length_mm": sc.seam.length * 1e3, "closed": sc.seam.closed}
    else:
        workpiece = {"type": "bent_pipe", "bend_radius_mm": sc.pipe.bend_radius * 1e3,
                     "diameter_mm": sc.pipe.diameter * 1e3,
                     "mitre_angles_deg": [round(float(np.rad2deg(m)), 6)
                                          for m in sc.pipe.mitre_angles]}
        seam_info = {"type": "mitre_oval", "mitre": sc.seam_index,
                     "alpha_deg": float(np.rad2deg(sc.seam_alpha))}
    return {
        "scene": sc.name, "cell": "zhang2012", "file": sc.path.name,
        "robots": [{"name": f"r{k}", "model": sc.robot_model, "joints": arm.n,
                    "ik": "closed form, all branches (spherical wrist)"} for k in (1, 2)],
        "tools": {"torch_T_E1_T1": _pose(sc.T_E1_T1), "gripper_T_E2_T2": _pose(sc.T_E2_T2)},
        "frames": {"T_R1_R2": _pose(sc.T_R1_R2), "T_R1_R2_source": sc.T_R1_R2_source,
                   "T_T2_u": _pose(sc.T_T2_u)},
        "workpiece": workpiece,
        "seam": {**seam_info, "arcs": arcs, "speed_mm_s": sc.weld.speed * 1e3,
                 "sample_step_s": sc.motion.dt},
        "weld": {"spot_mm": [float(v) * 1e3 for v in sc.weld.spot],
                 "travel_yaw_deg": float(np.rad2deg(sc.weld.travel_yaw)),
                 "torch_roll_deg": float(np.rad2deg(sc.weld.torch_roll))},
        "output": {"video": sc.output.video, "size": [sc.output.width, sc.output.height],
                   "fps": sc.output.fps, "plots": sc.output.plots},
    }


def _text(d: dict, indent: str = "") -> list[str]:
    lines = []
    for k, v in d.items():
        if isinstance(v, dict) and not ({"xyz_mm", "R"} >= set(v)):
            lines.append(f"{indent}{k}:")
            lines += _text(v, indent + "  ")
        elif isinstance(v, dict):
            lines.append(f"{indent}{k}: xyz {v['xyz_mm']} mm, R {v['R']}")
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            lines.append(f"{indent}{k}:")
            for item in v:
                lines.append(f"{indent}  - " + ", ".join(f"{a}: {_fmt(b)}"
                                                        for a, b in item.items()))
        else:
            lines.append(f"{indent}{k}: {_fmt(v)}")
    return lines


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, dict):
        return ", ".join(f"{a}: {_fmt(b)}" for a, b in v.items())
    return str(v)


def check(args: argparse.Namespace) -> int:
    from . import scene

    d = describe(scene.load(args.scene))
    if args.json:
        sys.stdout.write(json.dumps(d, indent=2) + "\n")
    else:
        sys.stdout.write(f"{args.scene}: valid\n" + "\n".join(_text(d)) + "\n")
    return 0
