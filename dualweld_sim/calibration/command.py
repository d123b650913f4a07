"""``dualweld calibrate POINTS.csv``: T_R1_R2 from the joint angles recorded at touch points.

Touch-point positions are FK(q) + R tool for each robot, with the calibration tool tip given in
the flange frame (``--tool1-mm``, ``--tool2-mm``). Output: a readable summary, or with ``--json``
exactly one JSON object on stdout.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from .. import robots
from ..errors import InputError
from .methods import calibrate_joints
from .touch_points import load_touch_points

#: default calibration tool tips in the flange frames, mm. Derived from Tables 2 and 3 of
#: Zhang & Ouyang (2012) by ``methods.fit_tool`` (tip = mean of R^T (p - p_flange) over P1..P3):
#: Robot1 (0, 0, 303), Robot2 (0, 0, 210), each within 0.011 mm (tests/test_calibration.py).
DEFAULT_TOOL1_MM: tuple[float, float, float] = (0.0, 0.0, 303.0)
DEFAULT_TOOL2_MM: tuple[float, float, float] = (0.0, 0.0, 210.0)
DEFAULT_ROBOT = "zhang2012_arm"
#: largest tool-tip offset from a flange, mm
MAX_TOOL_MM = 10_000.0


def _fmt_mm(v: tuple[float, ...] | np.ndarray) -> str:
    return ",".join(f"{x:g}" for x in v)


def parse_vector_mm(text: str, option: str) -> np.ndarray:
    """'X,Y,Z' in mm -> (3,) in metres; InputError naming the option on a bad value."""
    parts = [s.strip() for s in text.split(",")]
    if len(parts) != 3:
        raise InputError(f"{option}: expected X,Y,Z (three numbers in mm), got {text!r}")
    try:
        v = [float(s) for s in parts]
    except ValueError:
        raise InputError(f"{option}: expected X,Y,Z (three numbers in mm), got {text!r}") from None
    if not all(math.isfinite(x) for x in v):
        raise InputError(f"{option}: values must be finite, got {text!r}")
    if max(abs(x) for x in v) > MAX_TOOL_MM:
        raise InputError(f"{option}: a tool tip more than {MAX_TOOL_MM:g} mm from the flange "
                         f"is not a calibration tool, got {text!r}")
    return np.asarray(v) * 1e-3


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``calibrate`` subcommand."""
    p = subparsers.add_parser(
        "calibrate",
        help="base frame of Robot2 in Robot1 (T_R1_R2) from touch-point joint angles",
        description="Compute T_R1_R2 (frame R2 in R1) from the joint angles of both robots at "
                    "N >= 3 touch points: the three-point method of Zhang & Ouyang (2012) when "
                    "N = 3 and Robot2 only turns joint 1, else a least-squares rigid fit. "
                    "Negative tool values need the '=' form: --tool1-mm=-5,0,303.")
    p.add_argument("points", metavar="POINTS.csv", type=Path,
                   help="CSV: point,r1_q1_deg..r1_q6_deg,r2_q1_deg..r2_q6_deg")
    p.add_argument("--tool1-mm", default=_fmt_mm(DEFAULT_TOOL1_MM), metavar="X,Y,Z",
                   help="Robot1's calibration tool tip in its flange frame, mm "
                        "(default %(default)s)")
    p.add_argument("--tool2-mm", default=_fmt_mm(DEFAULT_TOOL2_MM), metavar="X,Y,Z",
                   help="Robot2's calibration tool tip in its flange frame, mm "
                        "(default %(default)s)")
    p.add_argument("--robot1", default=DEFAULT_ROBOT, help="Robot1's model (default %(default)s)")
    p.add_argument("--robot2", default=DEFAULT_ROBOT, help="Robot2's model (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the calibration; returns the exit code (0). Bad input raises InputError."""
    tool1_m = parse_vector_mm(args.tool1_mm, "--tool1-mm")
    tool2_m = parse_vector_mm(args.tool2_mm, "--tool2-mm")
    arms = []
    for option, name in (("--robot1", args.robot1), ("--robot2", args.robot2)):
        try:
            arms.append(robots.get(name, cell="zhang2012"))  # touch-point calibration of arms
        except InputError as exc:
            raise InputError(f"{option}: {exc}") from None
    arm1, arm2 = arms
    touch = load_touch_points(args.points)
    try:
        cal, p_R1, p_R2 = calibrate_joints(touch.q_r1, touch.q_r2, tool1_m, tool2_m, arm1, arm2,
                                           touch.names)
    except InputError as exc:  # name the file in geometry errors (too few, repeated, collinear)
        raise InputError(f"{args.points}: {exc}") from None
    res_mm = cal.residuals_m * 1e3
    if args.json:
        out = {
            "T_R1_R2": cal.T_R1_R2.tolist(),
            "residuals_mm": res_mm.tolist(),
            "method": cal.method,
            "points": list(cal.point_names),
            "max_residual_mm": float(res_mm.max()),
            "tool1_mm": (tool1_m * 1e3).tolist(),
            "tool2_mm": (tool2_m * 1e3).tolist(),
            "robot1": arm1.name,
            "robot2": arm2.name,
            "source": str(args.points),
        }
        sys.stdout.write(json.dumps(out) + "\n")
        return 0
    T_mm = cal.T_R1_R2.copy()
    T_mm[:3, 3] *= 1e3
    lines = [f"T_R1_R2 (frame R2 in R1; rotation, translation in mm) from {len(res_mm)} touch "
             f"points of {args.points}",
             f"method: {cal.method}"]
    for row in T_mm:
        lines.append("  [" + " ".join(f"{x:10.6f}" for x in row[:3]) + f" {row[3]:12.4f} ]")
    lines.append("residuals |T_R1_R2 p_R2 - p_R1| (mm):")
    for name, r, a, b in zip(cal.point_names, res_mm, p_R1 * 1e3, p_R2 * 1e3):
        lines.append(f"  {name:>6}: {r:8.4f}   p_R1 = ({a[0]:.3f}, {a[1]:.3f}, {a[2]:.3f})   "
                     f"p_R2 = ({b[0]:.3f}, {b[1]:.3f}, {b[2]:.3f})")
    lines.append(f"  max {res_mm.max():.4f}, rms {cal.rms_residual_m * 1e3:.4f}")
    lines.append(f"tool tips in the flange frames (mm): tool1 ({_fmt_mm(tool1_m * 1e3)}), "
                 f"tool2 ({_fmt_mm(tool2_m * 1e3)})"
                 + ("  [defaults derived from Tables 2 and 3]"
                    if np.allclose(tool1_m * 1e3, DEFAULT_TOOL1_MM)
                    and np.allclose(tool2_m * 1e3, DEFAULT_TOOL2_MM) else ""))
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
