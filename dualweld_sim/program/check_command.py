"""``dualweld program check PROGRAM_DIR [--run RUN_DIR] [--json]``."""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("program", help="robot programs: check one by re-simulating it",
                              description="Robot programs written by `dualweld run` / "
                                          "`dualweld export`.")
    sub = p.add_subparsers(dest="program_command", metavar="ACTION")
    c = sub.add_parser("check", help="read a program back, run it as the controller would, "
                                     "simulate and check it against its run",
                       description="Exit 0 every check passed, 1 a check failed, 2 a "
                                   "malformed program (file:line).")
    c.add_argument("program_dir", help="a program folder (RUN_DIR/program, or rapid/ or krl/)")
    c.add_argument("--run", default=None,
                   help="the run it was exported from (default: the folder above)")
    c.add_argument("--json", action="store_true", help="print the outcome as JSON")
    c.set_defaults(func=run)
    p.set_defaults(func=lambda a: (p.print_help(sys.stderr), 2)[1])


def _fmt(r) -> str:
    m = r.metrics
    verdict = "PASSED" if r.passed else "FAILED: " + ", ".join(c.name for c in r.checks
                                                               if not c.passed)
    return (f"{r.dialect} ({r.folder}): {verdict}\n"
            f"  weld targets {m['weld_targets']} for {m['planned_weld_samples']} planned "
            f"samples (1/{1 / max(m['weld_target_ratio'], 1e-12):.1f})\n"
            f"  seam deviation commanded {m['max_planned_seam_deviation_mm']:.4f} mm, "
            f"simulated {m['max_seam_deviation_mm']:.4f} mm; downhand "
            f"{m['max_downhand_deviation_deg']:.4f} deg; torch angle "
            f"{m['max_torch_angle_deviation_deg']:.4f} deg\n"
            f"  joints vs plan (welding) {m['max_joint_deviation_from_plan_deg']:.4f} deg; "
            f"joint speed ratio {m['max_joint_speed_ratio']:.3f}; min clearance "
            f"{m['min_clearance_mm']:.1f} mm; collisions {len(m['collisions'])}\n"
            f"  program {m['program_time_s']:.2f} s, plan {m['planned_time_s']:.2f} s\n"
            + "".join(f"  {c.name}: {c.detail}\n" for c in r.checks if not c.passed))


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from .check import check_program

    say = (lambda m: None) if args.json else (lambda m: sys.stderr.write(m + "\n"))
    results = check_program(Path(args.program_dir), Path(args.run) if args.run else None, say)
    if args.json:
        sys.stdout.write(json.dumps([r.as_dict() for r in results], indent=1,
                                    default=float) + "\n")
    else:
        sys.stdout.write("".join(_fmt(r) for r in results))
    return 0 if all(r.passed for r in results) else 1
