"""``dualweld run [SCENE] [--out DIR] [--no-video | --preview] [--no-plots] [--no-html] [--junit FILE]``."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("run", help="plan, simulate, check and render a welding pass",
                              description="Run a scene end to end (default: Zhang & Ouyang "
                                          "seam 2) and write report, tables, plots and MP4.")
    p.add_argument("scene", nargs="?", default=None, help="scene TOML file (default: seam 2)")
    p.add_argument("--out", default="out", help="output folder (default: ./out)")
    p.add_argument("--no-video", action="store_true", help="skip the MP4")
    p.add_argument("--preview", action="store_true",
                   help="a quick MP4 for iterating on a scene: 480 pixels wide at 10 frames/s "
                        "(a third of the frames at a quarter of the pixels)")
    p.add_argument("--no-plots", action="store_true",
                   help="skip the plots (about 2 s of a run without video; for sweeps and CI)")
    p.add_argument("--no-html", action="store_true", help="skip pass.html, the 3-D view")
    p.add_argument("--junit", default=None, help="also write the checks as JUnit XML here")
    p.set_defaults(func=run)


def _check_output_paths(out: Path, junit: Path | None) -> None:
    """Refuse unusable --out / --junit paths before any work (InputError, exit 2)."""
    from .report.outdir import check_output_paths

    check_output_paths(out, junit)


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from . import pipeline, scene

    sc = scene.load(args.scene)
    _check_output_paths(Path(args.out), Path(args.junit) if args.junit else None)
    if args.preview and args.no_video:
        from .errors import InputError

        raise InputError("--preview renders the MP4 that --no-video skips: give one of them")
    res = pipeline.run(sc, Path(args.out),
                       video=False if args.no_video else (True if args.preview else None),
                       junit=Path(args.junit) if args.junit else None,
                       progress=True, plots=False if args.no_plots else None,
                       html=False if args.no_html else None,
                       preview=args.preview)
    rep = res.report
    for w in rep.get("weld", {}).get("warnings", []):
        sys.stderr.write(f"warning: {w}\n")
    for line in rep.get("remedies", []):
        sys.stderr.write(f"likely remedy: {line}\n")
    m = rep["metrics"]
    if "failure" in rep:
        f = rep["failure"]
        sys.stdout.write(f"{sc.name}: FAILED at {f['time_s']:.2f} s ({f['segment']}, "
                         f"{f['cause']}): {f['detail']}\n  outputs in {res.out_dir}\n")
        _search_hint(args.scene or sc.path, sc.cell)
        return res.exit_code
    verdict = "PASSED" if rep["passed"] else "FAILED: " + ", ".join(rep["failed_checks"])
    sys.stdout.write(
        f"{sc.name}: {verdict}\n"
        f"  seam deviation planned {m['max_planned_seam_deviation_mm']:.2e} mm, simulated "
        f"{m['max_seam_deviation_mm']:.3f} mm; downhand {m['max_downhand_deviation_deg']:.2e} "
        f"deg; torch angle {m['max_torch_angle_deviation_deg']:.2e} deg\n"
        f"  joint speed ratio {m['max_joint_speed_ratio']:.3f}; min clearance "
        f"{m['min_clearance_mm']:.1f} mm; collisions {len(m['collisions'])}\n"
        + (f"  path error {m['max_path_error_m']:.2e} m (ours)"
           + (f", {m['paper_law_max_path_error_m']:.2e} m (eq. 13, the paper's law)"
              if "paper_law_max_path_error_m" in m else "") + "\n"
           if "max_path_error_m" in m else "")
        + f"  outputs in {res.out_dir}\n")
    if not rep["passed"]:
        _search_hint(args.scene or sc.path, sc.cell)
    return res.exit_code


def _search_hint(scene_arg, cell: str) -> None:
    """A failing scene: the sweep command that would search a placement for it."""
    from .sweep.search import hint

    line = hint(scene_arg, cell)
    if line:
        sys.stdout.write(line + "\n")
