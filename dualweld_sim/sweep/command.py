"""``dualweld sweep SWEEP.toml --out DIR [--scheduler ADDR] [--workers N]`` and
``dualweld sweep --search SCENE --out DIR``: grids, Monte Carlo tolerance studies and placement
searches of a scene on Dask (a LocalCluster by default; DASK_SCHEDULER_ADDRESS honoured)."""
from __future__ import annotations

import argparse
import os
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "sweep", help="run a grid, a Monte Carlo tolerance study or a placement search on Dask",
        description="Vary a scene by dotted keys and run every case (in-process, one thread "
                    "each) on a Dask LocalCluster, or on a cluster given by --scheduler or "
                    "DASK_SCHEDULER_ADDRESS. Writes DIR/results.csv, DIR/cases/<id>/scene.toml, "
                    "DIR/summary.md, DIR/plots/ (a search: DIR/best.toml).")
    p.add_argument("sweep", nargs="?", default=None, help="sweep file (TOML)")
    p.add_argument("--search", metavar="SCENE", default=None,
                   help="instead of a sweep file: search a placement for SCENE (200 candidates)")
    p.add_argument("--out", required=True, help="output folder (a rerun resumes from its cases)")
    p.add_argument("--scheduler", default=None,
                   help="Dask scheduler address tcp://HOST:PORT (default: "
                        "DASK_SCHEDULER_ADDRESS, else a local cluster)")
    p.add_argument("--workers", type=int, default=None,
                   help="local cluster: worker processes (default: the CPU count)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from ..errors import InputError
    from . import spec as spec_mod

    if (args.sweep is None) == (args.search is None):
        raise InputError("give a sweep file, or --search SCENE (not both)")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1 (got {args.workers})")
    out = Path(args.out)
    if args.search is not None:
        from .search import default_spec

        sp = default_spec(args.search, out)
    else:
        sp = spec_mod.read(args.sweep)
    if sp.kind == "search":
        from .search import run_search

        return run_search(sp, out, args.scheduler, args.workers)
    from .run import run_sweep

    return run_sweep(sp, out, args.scheduler, args.workers)
