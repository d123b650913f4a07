#!/usr/bin/env python3
"""Measure both CLIK laws on the helix of eq. (14) with the FD-V8 + positioner cell.

    python scripts/clik_helix.py            # table
    python scripts/clik_helix.py --json     # machine-readable
    python scripts/clik_helix.py --rk4      # also eq. (13) with a 4th-order fixed-step solver

Prints, per law: the maximum path error (m), torch-axis error and downhand deviation (deg),
whether every joint stayed in range, the speed-limit ratios (max |qdot| / max speed per joint,
from finite differences of the samples), and the run time (s).
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
import time

import numpy as np

from dualweld_sim.kinematics.clik.our_law import our_law
from dualweld_sim.kinematics.clik.paper_law import Integrator, paper_law
from dualweld_sim.kinematics.clik.start import solve_start
from dualweld_sim.robots import fdv8
from dualweld_sim.seams.helix import Helix


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--dt-ours", type=float, default=0.01, help="our law's sampling step, s")
    ap.add_argument("--dt-paper", type=float, default=1e-3, help="eq. (13)'s fixed step, s")
    ap.add_argument("--kp", type=float, default=100.0, help="eq. (13)'s gain, 1/s")
    ap.add_argument("--work-angle-deg", type=float, default=0.0)
    ap.add_argument("--travel-angle-deg", type=float, default=0.0)
    ap.add_argument("--rk4", action="store_true", help="also run eq. (13) with RK4")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)

    cell, helix = fdv8.make_cell(), Helix()
    work, travel = np.deg2rad(args.work_angle_deg), np.deg2rad(args.travel_angle_deg)
    t0 = time.perf_counter()
    q0 = solve_start(cell, helix, work_angle=work, travel_angle=travel)
    t_start = time.perf_counter() - t0
    runs = [our_law(cell, helix, dt=args.dt_ours, q0=q0, work_angle=work, travel_angle=travel),
            paper_law(cell, q0, helix, kp=args.kp, dt=args.dt_paper)]
    if args.rk4:
        runs.append(paper_law(cell, q0, helix, kp=args.kp, dt=args.dt_paper,
                              integrator=Integrator.RK4))
    out = {
        "command": "python scripts/clik_helix.py " + " ".join(sys.argv[1:] if argv is None
                                                               else argv),
        "start_q_deg": [round(float(v), 4) for v in np.rad2deg(q0)],
        "start_solve_time_s": t_start,
        "joint_names": list(cell.joint_names),
        "runs": [r.summary() for r in runs],
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"start q (deg, [J1..J6, P]): {out['start_q_deg']}  ({t_start:.2f} s)")
    for s in out["runs"]:
        ratios = " ".join(f"{n}={r:.3f}" for n, r in zip(cell.joint_names, s["speed_ratio"]))
        print(f"\n{s['law']}  (step {s['dt_s']:g} s, {s['samples']} samples, "
              f"{s['run_time_s']:.2f} s)")
        print(f"  max path error      {s['max_path_error_m']:.3e} m")
        if "max_midpoint_path_error_m" in s:
            print(f"  ... between samples {s['max_midpoint_path_error_m']:.3e} m "
                  "(joints interpolated linearly)")
        print(f"  max axis error      {s['max_axis_error_deg']:.3e} deg")
        print(f"  max downhand dev.   {s['max_downhand_deviation_deg']:.3e} deg")
        print(f"  positioner turn     {s['positioner_turn_deg']:.2f} deg")
        print(f"  all joints in range {s['all_in_range']}")
        print(f"  speed ratios        {ratios}")
        if "max_iterations" in s:
            print(f"  Newton iterations   max {s['max_iterations']}, "
                  f"mean {s['mean_iterations']:.2f} per sample")
    return 0


if __name__ == "__main__":
    sys.exit(main())
