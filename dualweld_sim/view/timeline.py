"""The checks of a pass sample by sample, for the page's live status and its red seam samples.

``checks.evaluate`` reduces each check to its worst value; here the same quantities are kept
per plan sample, in the units report.json gives them (mm, deg, ratio), with the check's limit,
so the page can say what holds at the current time. Checks with no per-sample meaning
(reach, rest at the ends, MuJoCo warnings) keep only their final verdict.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks.evaluate import PassData, seam_errors


@dataclass(frozen=True)
class CheckSeries:
    """One check over the pass: ``values`` (N,) at the plan samples in ``unit`` (NaN where it is
    not evaluated, e.g. seam checks outside welding), ``fails`` (N,) where the sample breaks
    the limit, ``limit`` in ``unit`` and whether the limit is a lower bound (clearance)."""

    name: str
    values: np.ndarray
    fails: np.ndarray
    limit: float
    unit: str
    lower_bound: bool = False


def _upper(name: str, values: np.ndarray, limit: float, unit: str, scale: float = 1.0
           ) -> CheckSeries:
    """A check passing where value <= limit (``checks.check.upper_bound``'s rule), SI in."""
    v = np.asarray(values, dtype=float)
    with np.errstate(invalid="ignore"):
        fails = np.nan_to_num(v, nan=-np.inf) > limit + 1e-15
    return CheckSeries(name, v * scale, fails, limit * scale, unit)


def check_series(pd: PassData, limits, collisions: list[dict]) -> list[CheckSeries]:
    """Per-sample series of the checks of ``checks.evaluate`` that vary along the pass:
    collisions (``collisions`` report.json's list: time_s, depth_mm), clearance per category,
    joint range, speed, acceleration, and the seam, downhand and torch-angle checks while
    welding (NaN elsewhere). Their worst values are the report's (tests/test_view.py)."""
    t = pd.t
    n = len(t)
    dt = float(t[1] - t[0]) if n > 1 else 1.0
    out: list[CheckSeries] = []

    depth = np.zeros(n)
    hit = np.zeros(n, dtype=bool)
    for c in collisions:   # a contact at any depth fails the check (checks.evaluate)
        i = int(np.clip(np.searchsorted(t, c["time_s"] - 1e-9), 0, n - 1))
        depth[i] = max(depth[i], float(c["depth_mm"]))
        hit[i] = True
    out.append(CheckSeries("collisions", depth, hit, 0.0, "mm"))
    for cat in pd.geo_plan.clearance:
        c = np.minimum(pd.geo_plan.clearance[cat], pd.geo_sim.clearance[cat])
        out.append(CheckSeries(f"clearance_{cat}", c * 1e3, c < limits.min_clearance,
                               limits.min_clearance * 1e3, "mm", lower_bound=True))

    over = np.max(np.maximum(pd.q_sim - pd.upper, pd.lower - pd.q_sim), axis=1)
    out.append(_upper("joint_range", over, 0.0, "deg", np.rad2deg(1.0)))
    qd_plan = np.gradient(pd.q_plan, dt, axis=0, edge_order=2)
    qdd_plan = np.gradient(qd_plan, dt, axis=0)
    qd_sim = np.gradient(pd.q_sim, dt, axis=0)
    ratio_v = np.maximum(np.max(np.abs(qd_plan) / pd.vmax, axis=1),
                         np.max(np.abs(qd_sim) / pd.vmax, axis=1))
    out.append(_upper("joint_speed", ratio_v, 1.0, "ratio"))
    out.append(_upper("joint_acceleration", np.max(np.abs(qdd_plan) / pd.amax, axis=1), 1.0,
                      "ratio"))

    w = pd.weld_index >= 0

    def at_weld(v: np.ndarray) -> np.ndarray:
        full = np.full(n, np.nan)
        full[w] = v
        return full

    _, dev_p, down_p, torch_p = seam_errors(pd.geo_plan, pd)
    _, dev_s, down_s, torch_s = seam_errors(pd.geo_sim, pd)
    out.append(_upper("planned_seam_deviation", at_weld(dev_p),
                      limits.max_planned_seam_deviation, "mm", 1e3))
    out.append(_upper("seam_deviation", at_weld(dev_s), limits.max_seam_deviation, "mm", 1e3))
    out.append(_upper("downhand_deviation", at_weld(np.maximum(down_s, down_p)),
                      limits.max_downhand_deviation, "deg", np.rad2deg(1.0)))
    out.append(_upper("torch_angle_deviation", at_weld(np.maximum(torch_s, torch_p)),
                      limits.max_torch_angle_deviation, "deg", np.rad2deg(1.0)))
    return out


def fail_spans(t: np.ndarray, fails: np.ndarray) -> list[tuple[float, float]]:
    """The time spans (t0, t1) s of consecutive failing samples, in order."""
    f = np.asarray(fails, dtype=bool)
    if not f.any():
        return []
    edges = np.diff(np.r_[0, f.astype(np.int8), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends)]


def seam_sample_failures(weld_index: np.ndarray, series: list[CheckSeries], n_seam: int
                         ) -> np.ndarray:
    """(M,) uint32 bit mask per seam sample: bit k set when check ``series[k]`` fails at a plan
    sample that welds that seam sample (at most 32 series)."""
    mask = np.zeros(n_seam, dtype=np.uint32)
    w = np.flatnonzero(weld_index >= 0)
    for k, s in enumerate(series[:32]):
        hit = w[s.fails[w]]
        np.bitwise_or.at(mask, weld_index[hit], np.uint32(1 << k))
    return mask
