"""``dualweld export RUN_DIR [--out DIR]``: the robot programs of a finished run."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("export", help="write the robot programs of a finished run",
                              description="Write the run's robot programs (RAPID, KRL: the "
                                          "run's [export] dialects) from plan.json, "
                                          "trajectory.csv and seam.csv.")
    p.add_argument("run_dir", help="the folder a `dualweld run` wrote")
    p.add_argument("--out", default=None,
                   help="where to write (default: RUN_DIR/exported; an existing folder is "
                        "refused)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..errors import InputError
    from .export import render
    from .runinfo import load_run
    from . import registry

    run_dir = Path(args.run_dir)
    out = Path(args.out) if args.out else run_dir / "exported"
    if out.exists():
        raise InputError(f"{out}: exists; give another --out (export never overwrites)")
    data = load_run(run_dir)
    desc, texts = render(data)
    if not texts:
        raise InputError(f"{run_dir / 'plan.json'}: no dialect of [export] "
                         f"{data.info['export']['dialects']} programs cell {data.cell}")
    tmp = out.with_name(out.name + ".part")
    if tmp.exists():
        raise InputError(f"{tmp}: exists (an interrupted export?); remove it")
    for name, files in texts.items():
        d = registry.get(name)
        (tmp / d.folder).mkdir(parents=True, exist_ok=True)
        for fname, text in files.items():
            with open(tmp / d.folder / fname, "w", encoding="utf-8", newline="\n") as f:
                f.write(text)
    tmp.rename(out)
    sys.stdout.write(f"{desc.scene}: {', '.join(texts)} into {out}; weld targets "
                     f"{desc.weld_targets} for {desc.planned_weld_samples} planned samples "
                     f"(1/{desc.planned_weld_samples / max(desc.weld_targets, 1):.1f})\n")
    return 0
