"""``dualweld scene check SCENE [--json]``: validate a scene and print what it resolves to.

No planning and no simulation: the robots and their IK method, the tools, the frames, the
workpiece, the seam with its length and the number of weld samples, the output settings. A cell
kind with a ``placement_problem(task)`` (the two-robot cell: its planner's kinematic first steps,
no clearance) says when the scene's placement cannot plan; that is a warning, and the command
that would search a placement for the scene is printed.
"""
from __future__ import annotations

import argparse
import json
import sys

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


def describe(sc) -> dict:
    """What a loaded scene resolves to (plain numbers: mm, deg, s): the envelope, then what its
    cell kind says of itself."""
    from . import cells, resources

    kind = cells.get(sc.cell)
    models = [str(resources.model_file(rel)) for rel in kind.model_files(sc)]  # exit 2 if gone
    d = {"scene": sc.name, "cell": kind.name, "file": sc.path.name, **kind.describe(sc),
         "models": models,
         "output": {"video": sc.output.video, "size": [sc.output.width, sc.output.height],
                    "fps": sc.output.fps, "plots": sc.output.plots}}
    problem = getattr(kind, "placement_problem", None)
    why = problem(sc) if problem is not None else None
    if why:
        d["placement_problem"] = why
    d["warnings"] = warnings(d)
    return d


def warnings(d: dict) -> list[str]:
    """What is valid but unlike a weld: a weld speed outside what arc welding uses
    (``report.weld_summary.ARC_WELD_SPEED_MM_S``; the cells' ``seam.speed_mm_s``)."""
    from .report.weld_summary import speed_warning

    seam = d.get("seam", {})
    speed = seam.get("speed_mm_s") if isinstance(seam, dict) else None
    w = None if speed is None else speed_warning(float(speed),
                                                 seam.get("max_speed_mm_s"))
    out = [w] if w else []
    if d.get("placement_problem"):
        out.append(f"the scene's placement cannot plan: {d['placement_problem']}")
    return out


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
    for w in d["warnings"]:
        sys.stderr.write(f"{args.scene}: warning: {w}\n")
    if args.json:
        sys.stdout.write(json.dumps(d, indent=2) + "\n")
    else:
        verdict = "valid" if not d["warnings"] else f"valid, {len(d['warnings'])} warning(s)"
        sys.stdout.write(f"{args.scene}: {verdict}\n" + "\n".join(_text(d)) + "\n")
    if d.get("placement_problem"):
        from .sweep.search import hint

        line = hint(args.scene, d["cell"])
        if line:
            (sys.stderr if args.json else sys.stdout).write(line + "\n")
    return 0
