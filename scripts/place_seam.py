#!/usr/bin/env python3
"""Placement search for a seam of the two-robot cell: welding spot, travel yaw, torch roll, grip.

    MUJOCO_GL=egl python scripts/place_seam.py SCENE [--budget N] [--seed S] [--verify K]

For the scene's seam (any type, mitre ovals included) the search varies

- the welding spot W in R1 (a box, ``--spot-lo-mm`` / ``--spot-hi-mm``), the travel yaw and the
  torch roll (full turns);
- the grip: the scene's T2_in_u turned about the gripped section's axis (T2's y axis) by any
  angle (only where the jaws still fit: the part's section at the grip must stay the one the
  jaws were built for, so a plate grip keeps its angle), slid along it (``--grip-slide-mm``),
  optionally flipped end for end (a half turn about T2's z axis); for the bent pipe
  (mitre ovals) the axis is that of the straight extension T2 sits on (a positive slide moves
  the grip towards the bend) and there is no flip;
- for a closed seam in pieces, where the first piece starts (a fraction of the loop).

Each candidate is scored by what the run would check, cheapest first: r1 reaches the spot; r2
reaches 48 samples of the seam; the planner (``cells/zhang2012/planner.plan_pass`` with the MuJoCo
clearance probe) plans the whole pass; then the planned pass's clearances (every category, every
4th sample, ``checks/geometry.evaluate_samples``), joint speed and acceleration ratios and joint
range margin. Score: a failed stage gives a negative score growing with how far it got; a planned
pass scores its smallest clearance (capped at 30 mm) minus penalties for speed or acceleration
ratios above 1. Random search (``--budget`` candidates, fixed ``--seed``: deterministic) over the
box, then rounds of Gaussian refinement around the best; ``--verify K`` runs the full pipeline
(MuJoCo simulation and every check, no video) on the K best passing candidates, as rounded in the
printed scene lines, and prints the report figures; with ``--jitter N`` a candidate is run only
if N random neighbours of it also pass the planned checks (the planner probes the joint-space
moves between the arcs and home and picks r2's branches by them, but it does not plan around
obstacles: where no branch combination clears, a placement can sit next to one whose move sweeps
the part through the torch). The best candidates are printed as TOML lines to paste into the
scene.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # run from a checkout without installing
    sys.path.insert(0, str(REPO))

# the search itself lives in the package (dualweld sweep's kind "search" uses it too)
from dualweld_sim import scene as scene_mod  # noqa: E402
from dualweld_sim.cells.zhang2012.placement import (Candidate, Result, Search,  # noqa: E402
                                                    SearchOptions, describe, printed_scene,
                                                    toml_lines, wrap)
from dualweld_sim.errors import InputError  # noqa: E402


def options(args: argparse.Namespace) -> SearchOptions:
    """The search space and scoring of the command line."""
    return SearchOptions(
        spot_lo_mm=tuple(args.spot_lo_mm), spot_hi_mm=tuple(args.spot_hi_mm),
        fixed_grip=args.fixed_grip,
        grip_xyz_mm=None if args.grip_xyz_mm is None else tuple(args.grip_xyz_mm),
        grip_rpy_deg=None if args.grip_rpy_deg is None else tuple(args.grip_rpy_deg),
        grip_range_deg=args.grip_range_deg, grip_slide_mm=tuple(args.grip_slide_mm),
        grip_steps=args.grip_steps, flip=args.flip, vary_start=args.vary_start,
        guided=args.guided, every=args.every, clearance_reserve_mm=args.clearance_reserve_mm)


def verify(search: Search, r: Result) -> dict:
    from dualweld_sim.pipeline import run

    sc = printed_scene(search, r.cand)
    with tempfile.TemporaryDirectory() as d:
        res = run(sc, Path(d) / "out", video=False, progress=False)
    rep = res.report
    return {"passed": rep["passed"], "failed": rep.get("failed_checks", []),
            "metrics": rep["metrics"], "timings": res.timings}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--budget", type=int, default=300, help="random candidates (default 300)")
    ap.add_argument("--refine", type=int, default=None,
                    help="refinement candidates (default: the budget)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--top", type=int, default=5, help="candidates printed")
    ap.add_argument("--verify", type=int, default=1,
                    help="run the full pipeline on this many of the best passing candidates")
    ap.add_argument("--spot-lo-mm", type=float, nargs=3, default=[500.0, 100.0, -700.0])
    ap.add_argument("--spot-hi-mm", type=float, nargs=3, default=[1700.0, 1500.0, 500.0])
    ap.add_argument("--fixed-grip", action="store_true", help="keep the scene's grip angle")
    ap.add_argument("--grip-xyz-mm", type=float, nargs=3, default=None,
                    help="the grip T2 in u the search starts from (default: the scene's)")
    ap.add_argument("--grip-rpy-deg", type=float, nargs=3, default=None,
                    help="its roll-pitch-yaw (default with --grip-xyz-mm: 0 0 0)")
    ap.add_argument("--grip-range-deg", type=float, default=180.0,
                    help="grip turns drawn within +- this (deg) of the scene's grip")
    ap.add_argument("--grip-slide-mm", type=float, nargs=2, default=[0.0, 0.0],
                    metavar=("LO", "HI"), help="grip moved along the gripped section's axis "
                    "(T2 y) within this range (mm)")
    ap.add_argument("--grip-steps", type=float, default=0.0,
                    help="grip turns on a grid of this many degrees (0: continuous)")
    ap.add_argument("--no-flip", dest="flip", action="store_false",
                    help="do not try the grip flipped end for end")
    ap.add_argument("--fixed-start", dest="vary_start", action="store_false",
                    help="keep the scene's seam start")
    ap.add_argument("--unguided", dest="guided", action="store_false",
                    help="draw yaw and roll uniformly (default: torch flange towards r1)")
    ap.add_argument("--jitter", type=int, default=0,
                    help="before a full run, plan this many neighbours of the candidate and skip "
                    "it unless all pass the planned checks (0: no such test)")
    ap.add_argument("--jitter-mm", type=float, default=2.0, help="neighbours' spot spread (mm)")
    ap.add_argument("--jitter-deg", type=float, default=0.5,
                    help="neighbours' yaw, roll and grip turn spread (deg)")
    ap.add_argument("--every", type=int, default=4, help="clearance every N planned samples")
    ap.add_argument("--clearance-reserve-mm", type=float, default=1.0,
                    help="planned clearance needed above the scene's limit to count as passing")
    ap.add_argument("--start-from", type=float, nargs=9, default=None,
                    metavar=("X", "Y", "Z", "YAW", "ROLL", "GRIP", "FLIP", "START", "SLIDE"),
                    help="also refine around this candidate (mm, deg, deg, deg, 0/1, fraction, "
                    "mm)")
    args = ap.parse_args(argv)
    import logging

    logging.getLogger("dualweld_sim").setLevel(logging.ERROR)
    try:
        sc = scene_mod.load(args.scene)
    except InputError as exc:
        print(f"place_seam: {exc}", file=sys.stderr)
        return 2
    t_start = time.perf_counter()
    search = Search(sc, options(args))   # (no end-for-end flip of the bent pipe's grip)
    rng = np.random.default_rng(args.seed)
    results: list[Result] = []

    def run_one(c: Candidate) -> Result:
        r = search.evaluate(c)
        results.append(r)
        return r

    if args.start_from is not None:
        x = args.start_from
        run_one(Candidate(np.array(x[:3]) * 1e-3, math.radians(x[3]), math.radians(x[4]),
                          math.radians(x[5]), int(x[6]), float(x[7]), x[8] * 1e-3))
    for i in range(args.budget):
        run_one(search.random(rng))
        if (i + 1) % 50 == 0:
            best = max(results, key=lambda r: r.score)
            print(f"[{i + 1}/{args.budget} random, {time.perf_counter() - t_start:.0f} s] best "
                  f"{describe(best)}", flush=True)
    n_ref = args.budget if args.refine is None else args.refine
    rounds = 4
    for k in range(rounds):
        scale = 1.0 / (2 ** k)
        elite = sorted(results, key=lambda r: -r.score)[:5]
        per = max(1, n_ref // rounds)
        for j in range(per):
            run_one(search.near(elite[j % len(elite)].cand, rng, scale))
        best = max(results, key=lambda r: r.score)
        print(f"[refine round {k + 1}/{rounds}, scale {scale:.3f}, "
              f"{time.perf_counter() - t_start:.0f} s] best {describe(best)}", flush=True)

    ranked = sorted(results, key=lambda r: -r.score)
    stages = {}
    for r in results:
        stages[r.stage] = stages.get(r.stage, 0) + 1
    print(f"\n{len(results)} candidates in {time.perf_counter() - t_start:.0f} s; stages reached: "
          + ", ".join(f"{k} {v}" for k, v in sorted(stages.items())))
    passing = [r for r in ranked if search.passes(r)]
    print(f"{len(passing)} pass the planned checks (clearance >= "
          f"{sc.limits.min_clearance * 1e3:g} + {args.clearance_reserve_mm:g} mm, speed and "
          "acceleration ratios <= 1, joints in range)")
    print("\nbest candidates:")
    for r in ranked[:args.top]:
        print("  " + describe(r))
    verified = None
    runs = 0
    # with --jitter, go down the passing list until --verify candidates have steady neighbours
    for r in (passing if args.jitter > 0 and passing else (passing or ranked)):
        if runs >= max(args.verify, 0):
            break
        if args.jitter > 0 and passing:
            # neighbours (spot +- jitter mm, yaw / roll / grip turn +- jitter deg, normal): a
            # placement next to a planner branch switch fails when nudged
            ok = 0
            for _ in range(args.jitter):
                c = r.cand
                n = search.evaluate(dataclasses.replace(
                    c, spot=c.spot + rng.normal(0, args.jitter_mm * 1e-3, 3),
                    yaw=wrap(c.yaw + rng.normal(0, math.radians(args.jitter_deg))),
                    roll=wrap(c.roll + rng.normal(0, math.radians(args.jitter_deg))),
                    grip=c.grip if args.fixed_grip else
                    wrap(c.grip + rng.normal(0, math.radians(args.jitter_deg)))))
                ok += search.passes(n)
            print(f"\n{ok}/{args.jitter} neighbours of {describe(r)} pass the planned checks")
            if ok < args.jitter:
                continue
        runs += 1
        v = verify(search, r)
        m = v["metrics"]
        print(f"\nfull run of {describe(r)}:\n  passed {v['passed']}"
              + (f" (failed: {', '.join(v['failed'])})" if v["failed"] else "")
              + f"; planned deviation {m['max_planned_seam_deviation_mm']:.3g} mm, simulated "
              f"{m['max_seam_deviation_mm']:.3g} mm, downhand {m['max_downhand_deviation_deg']:.3g}"
              f" deg, torch angle {m['max_torch_angle_deviation_deg']:.3g} deg, min clearance "
              f"{m['min_clearance_mm']:.1f} mm, speed ratio {m['max_joint_speed_ratio']:.2f}")
        if v["passed"] and verified is None:
            verified = r
    best = verified or (passing[0] if passing else ranked[0])
    print("\nscene lines for the best candidate"
          + ("" if verified else " (NOT verified to pass)") + ":\n" + toml_lines(search, best))
    return 0 if verified is not None else 1


if __name__ == "__main__":
    raise SystemExit(main())
