"""``dualweld scene list [--json]``: the bundled scenes, by the name ``dualweld run NAME`` takes.

Prints one line per scene (name, cell, description), or with ``--json`` one JSON array of
``{"name", "cell", "description", "path"}`` objects, sorted by name. Only each file's ``[scene]``
table is read (see resources.bundled_scenes): listing never loads models or meshes.
"""
from __future__ import annotations

import argparse
import json
import sys

from . import resources


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``list`` under the ``scene`` subcommand's actions."""
    p = subparsers.add_parser("list", help="list the bundled scenes",
                              description="List the scenes that ship with the package: the "
                                          "name that `dualweld run NAME` takes, the cell kind "
                                          "and the description.")
    p.add_argument("--json", action="store_true", help="print one JSON array")
    p.set_defaults(func=list_scenes)


def table(scenes: list[resources.BundledScene]) -> str:
    """Aligned text lines: name, cell, description."""
    rows = [("NAME", "CELL", "DESCRIPTION")] + [(s.name, s.cell, s.description) for s in scenes]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    return "".join(f"{a:<{w0}}  {b:<{w1}}  {c}".rstrip() + "\n" for a, b, c in rows)


def list_scenes(args: argparse.Namespace) -> int:
    scenes = resources.bundled_scenes()
    if args.json:
        sys.stdout.write(json.dumps([{"name": s.name, "cell": s.cell, "description": s.description,
                                      "path": str(s.path)} for s in scenes], indent=2) + "\n")
    else:
        sys.stdout.write(table(scenes))
    return 0
