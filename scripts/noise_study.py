"""Noise study of the base-frame calibration: 3 points (the paper's method) vs 10 (least squares).

Ground truth: T_R1_R2 as calibrated from Tables 2 and 3 (docs/calibration.md). Every trial adds
independent Gaussian noise (sigma per coordinate, default 0.05 mm) to every touch point in both
frames and calibrates; the error of the result is the distance between its origin and the true
one (mm) and the angle of the rotation between them (deg).

* 3 points: the paper's pattern, Robot2 at the joint angles of Table 3 (joint 1 at 0, -45,
  -80 deg), Robot1 touching the same tips; solved by the three-point method and, for comparison,
  by least squares.
* N points (default 10): spread configurations in the common workspace: candidate tips drawn in a
  box around the paper's touch area, at least 0.6 m from either joint-1 axis, kept where both
  robots reach them (exact IK, joint ranges) with Robot2's tool pointing down and Robot1's
  horizontal (as in Tables 2 and 3), then the N most spread (farthest-point sampling); solved by
  least squares.

Usage: python scripts/noise_study.py [--trials 1000] [--sigma-mm 0.05] [--points 10]
       [--seed 2012] [--json]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from dualweld_sim import robots
from dualweld_sim.calibration import least_squares, load_touch_points, three_point
from dualweld_sim.calibration.command import DEFAULT_TOOL1_MM, DEFAULT_TOOL2_MM
from dualweld_sim.calibration.methods import apply, calibrate_joints, tool_tip_positions, transform
from dualweld_sim.robots.arm import Arm

ROOT = Path(__file__).resolve().parents[1]
POINTS_CSV = ROOT / "scenes" / "zhang2012_calibration.csv"
TOOL1_M = np.array(DEFAULT_TOOL1_MM) * 1e-3
TOOL2_M = np.array(DEFAULT_TOOL2_MM) * 1e-3
#: candidate touch points, box in R1 (m): around the paper's P1..P3 (z = -0.4 m)
BOX_LO_M = np.array([0.4, 0.1, -0.8])
BOX_HI_M = np.array([2.0, 1.7, 0.0])
#: candidate tips at least this far from either robot's joint-1 axis, m
MIN_AXIS_DISTANCE_M = 0.6


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def reaches(arm: Arm, R: np.ndarray, tip: np.ndarray, tool: np.ndarray) -> np.ndarray | None:
    """An in-range joint vector putting the tool tip at ``tip`` with flange rotation R, or None."""
    sols = arm.ik(transform(R, tip - R @ tool))
    return sols[0] if len(sols) else None


def spread_configurations(arm: Arm, T_R1_R2: np.ndarray, n: int, rng: np.random.Generator,
                          n_candidates: int = 400) -> tuple[np.ndarray, np.ndarray, int]:
    """n touch configurations (q_r1, q_r2), each (n, 6) rad, spread over the common workspace,
    and how many of the candidate tips both robots reached."""
    T_R2_R1 = np.linalg.inv(T_R1_R2)
    down = np.diag([1.0, -1.0, -1.0])  # flange z = -z of the base
    horizontal = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # flange z = +x
    cand_p, cand_q1, cand_q2 = [], [], []
    for _ in range(n_candidates):
        p_R1 = rng.uniform(BOX_LO_M, BOX_HI_M)
        p_R2 = apply(T_R2_R1, p_R1[None])[0]
        if min(np.hypot(*p_R1[:2]), np.hypot(*p_R2[:2])) < MIN_AXIS_DISTANCE_M:
            continue  # keep clear of either robot's joint-1 axis (its own column)
        R2 = rot_z(rng.uniform(-np.pi, np.pi)) @ down  # any roll about the tool axis
        # Robot1's tool horizontal, pointing roughly away from its base (+-60 deg), any roll
        # about the tool axis
        az = np.arctan2(p_R1[1], p_R1[0]) + rng.uniform(-np.pi / 3, np.pi / 3)
        R1 = rot_z(az) @ horizontal @ rot_z(rng.uniform(-np.pi, np.pi))
        q1 = reaches(arm, R1, p_R1, TOOL1_M)
        q2 = reaches(arm, R2, p_R2, TOOL2_M) if q1 is not None else None
        if q2 is not None:
            cand_p.append(p_R1)
            cand_q1.append(q1)
            cand_q2.append(q2)
    if len(cand_p) < n:
        raise RuntimeError(f"only {len(cand_p)} reachable candidates for {n} points")
    P = np.array(cand_p)
    chosen = [int(np.argmin(np.linalg.norm(P - P.mean(axis=0), axis=1)))]
    for _ in range(n - 1):  # farthest-point sampling
        d = np.min(np.linalg.norm(P[:, None] - P[chosen][None], axis=-1), axis=1)
        chosen.append(int(np.argmax(d)))
    return np.array(cand_q1)[chosen], np.array(cand_q2)[chosen], len(cand_p)


def errors(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    """(origin error mm, rotation angle error deg) of an estimate against the truth."""
    dp = np.linalg.norm(T_est[:3, 3] - T_true[:3, 3]) * 1e3
    c = (np.trace(T_est[:3, :3].T @ T_true[:3, :3]) - 1) / 2
    return float(dp), float(np.rad2deg(np.arccos(np.clip(c, -1.0, 1.0))))


def summarise(e: np.ndarray) -> dict[str, float]:
    return {"mean": float(e.mean()), "p95": float(np.percentile(e, 95)), "max": float(e.max())}


def study(trials: int, sigma_mm: float, n_points: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    arm = robots.get("zhang2012_arm")
    touch = load_touch_points(POINTS_CSV)
    cal, _, _ = calibrate_joints(touch.q_r1, touch.q_r2, TOOL1_M, TOOL2_M, arm, arm, touch.names)
    T_true = cal.T_R1_R2
    sigma = sigma_mm * 1e-3

    p3_R2 = tool_tip_positions(arm, touch.q_r2, TOOL2_M)
    p3_R1 = apply(T_true, p3_R2)
    qn_r1, qn_r2, n_reach = spread_configurations(arm, T_true, n_points, rng)
    pn_R1 = tool_tip_positions(arm, qn_r1, TOOL1_M)
    pn_R2 = tool_tip_positions(arm, qn_r2, TOOL2_M)
    assert np.allclose(apply(T_true, pn_R2), pn_R1, atol=1e-9)

    cases = {
        "3 points, three_point (paper)": (p3_R1, p3_R2, lambda a, b: three_point(a, b, touch.q_r2)),
        "3 points, least_squares": (p3_R1, p3_R2, least_squares),
        f"{n_points} points, least_squares": (pn_R1, pn_R2, least_squares),
    }
    out: dict = {"trials": trials, "sigma_mm": sigma_mm, "seed": seed, "n_points": n_points,
                 "candidates_reachable": n_reach,
                 "spread_points_R1_mm": (pn_R1 * 1e3).round(1).tolist(), "cases": {}}
    for name, (a, b, solve) in cases.items():
        e = np.array([errors(solve(a + rng.normal(0, sigma, a.shape),
                                   b + rng.normal(0, sigma, b.shape)).T_R1_R2, T_true)
                      for _ in range(trials)])
        out["cases"][name] = {"position_error_mm": summarise(e[:, 0]),
                              "rotation_error_deg": summarise(e[:, 1])}
    return out


def table(res: dict) -> str:
    lines = [f"noise sigma {res['sigma_mm']} mm per coordinate on every touch point (both frames), "
             f"{res['trials']} trials, seed {res['seed']}",
             f"({res['n_points']} spread points chosen from {res['candidates_reachable']} "
             "candidate tips both robots reach)",
             "",
             "| case | position error mean / p95 / max (mm) "
             "| rotation error mean / p95 / max (deg) |",
             "|---|---|---|"]
    for name, c in res["cases"].items():
        p, r = c["position_error_mm"], c["rotation_error_deg"]
        lines.append(f"| {name} | {p['mean']:.3f} / {p['p95']:.3f} / {p['max']:.3f} "
                     f"| {r['mean']:.4f} / {r['p95']:.4f} / {r['max']:.4f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--sigma-mm", type=float, default=0.05)
    ap.add_argument("--points", type=int, default=10)
    ap.add_argument("--seed", type=int, default=2012)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    res = study(args.trials, args.sigma_mm, args.points, args.seed)
    if args.json:
        sys.stdout.write(json.dumps(res) + "\n")
    else:
        print(table(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
