"""Evaluate a planned and simulated pass against the scene's limits: checks and metrics."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import transforms as tf
from .check import Check, upper_bound
from .geometry import SampleGeometry


@dataclass(frozen=True)
class PassData:
    """What the checks read, all SI: times (N,), planned and simulated joints (N, 12), geometry
    of both, weld index (N,), seam points/normals/tangents in work_frame (M, 3), the torch tip
    frame in the seam frame, joint limits (12,) and the plan failure (if any)."""

    t: np.ndarray
    q_plan: np.ndarray
    q_sim: np.ndarray
    geo_plan: SampleGeometry
    geo_sim: SampleGeometry
    weld_index: np.ndarray
    seam_p: np.ndarray
    seam_t: np.ndarray
    seam_n: np.ndarray
    T_S_T1: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    vmax: np.ndarray
    amax: np.ndarray
    #: the layers of a multi-pass plan (``planning.passes.PassLayout``; None for one pass): the
    #: torch axis is then each pass's, and the pass offsets are checked
    passes: Any = None
    #: the weld process along the seam, as the Plan's fields of the same names (None: none)
    seam_T_S_T1: np.ndarray | None = None
    seam_table_angles: np.ndarray | None = None
    seam_weave: np.ndarray | None = None
    seam_lateral: np.ndarray | None = None
    seam_s: np.ndarray | None = None
    weave: object = None
    #: the joint names (``robot/jointK``) in column order, for the limit checks' details
    names: tuple[str, ...] = ()


def pass_data(plan, joints, q_sim: np.ndarray, geo_plan: SampleGeometry,
              geo_sim: SampleGeometry) -> PassData:
    """What the checks read of a planned (``planning.plan.Plan``) and simulated pass
    (simulated joints q_sim (N, n) rad), with the cell's ``cells.JointSet`` limits."""
    return PassData(t=plan.t, q_plan=plan.q, q_sim=q_sim, geo_plan=geo_plan, geo_sim=geo_sim,
                    weld_index=plan.weld_index, seam_p=plan.seam_p, seam_t=plan.seam_t,
                    seam_n=plan.seam_n, T_S_T1=plan.T_S_T1, lower=joints.lower,
                    upper=joints.upper, vmax=joints.max_speed, amax=joints.max_accel,
                    passes=plan.passes,
                    seam_T_S_T1=plan.seam_T_S_T1, seam_table_angles=plan.seam_table_angles,
                    seam_weave=plan.seam_weave, seam_lateral=plan.seam_lateral,
                    seam_s=plan.seam_s, weave=plan.weave, names=tuple(joints.names))


def seam_errors(geo: SampleGeometry, pd: PassData) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                            np.ndarray]:
    """At welding samples: times, tip-to-seam distance (m), downhand and torch-axis angles (rad)."""
    w = pd.weld_index >= 0
    idx = pd.weld_index[w]
    T_u = geo.T_u[w]
    R_u = T_u[:, :3, :3]
    p_world = np.einsum("nij,nj->ni", R_u, pd.seam_p[idx]) + T_u[:, :3, 3]
    dev = np.linalg.norm(geo.tip[w] - p_world, axis=1)
    n_world = np.einsum("nij,nj->ni", R_u, pd.seam_n[idx])
    downhand = tf.angle_between(n_world, np.array([0.0, 0.0, 1.0]))
    # desired torch axis: the seam frame's rotation times the torch attitude's z column
    t_world = np.einsum("nij,nj->ni", R_u, pd.seam_t[idx])
    y_world = np.cross(n_world, t_world)
    R_S = np.stack([t_world, y_world, n_world], axis=-1)
    if getattr(pd, "passes", None) is not None:  # each pass's own torch angles
        axis_des = np.einsum("nij,nj->ni", R_S, pd.passes.seam_axis(idx))
    elif getattr(pd, "seam_T_S_T1", None) is not None:  # an angle table's, per seam sample
        axis_des = np.einsum("nij,nj->ni", R_S, pd.seam_T_S_T1[idx][:, :3, 2])
    else:
        axis_des = R_S @ pd.T_S_T1[:3, 2]
    torch = tf.angle_between(geo.axis[w], axis_des)
    return pd.t[w], dev, downhand, torch


def evaluate(pd: PassData, limits, contacts, warnings: dict[str, int],
             plan_failure=None) -> tuple[list[Check], dict]:
    """All checks (see docs) and the report metrics."""
    t = pd.t
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    checks: list[Check] = []

    # reach: the plan covers the whole seam
    if plan_failure is not None:
        checks.append(Check("reach", False, 1.0, 0.0, "failures", plan_failure.time,
                            f"{plan_failure.robot} {plan_failure.segment}: {plan_failure.detail}"))
    else:
        checks.append(Check("reach", True, 0.0, 0.0, "failures", None,
                            "every seam sample has an in-range IK solution for both robots"))

    # collisions: penetrating contacts in the simulation, and negative planned clearance
    depth = max((c.depth for c in contacts), default=0.0)
    first = min((c.time for c in contacts), default=None)
    names = sorted({f"{c.geom1} / {c.geom2}" for c in contacts})
    checks.append(Check("collisions", not contacts, depth * 1e3, 0.0, "mm", first,
                        "; ".join(names[:10])))
    # clearance by category (planned geometry, the lower of planned and simulated)
    min_clear = np.inf
    for cat in pd.geo_plan.clearance:
        c = np.minimum(pd.geo_plan.clearance[cat], pd.geo_sim.clearance[cat])
        i = int(np.argmin(c))
        pair = pd.geo_sim.closest[cat][i] if pd.geo_sim.clearance[cat][i] <= \
            pd.geo_plan.clearance[cat][i] else pd.geo_plan.closest[cat][i]
        min_clear = min(min_clear, float(c[i]))
        checks.append(Check(f"clearance_{cat}", bool(c[i] >= limits.min_clearance),
                            float(c[i]) * 1e3, limits.min_clearance * 1e3, "mm", float(t[i]),
                            f"closest: {pair[0]} / {pair[1]}" if pair[0] else
                            "nothing within the 50 mm contact margin"))

    # joint ranges (simulated), speeds and accelerations (planned and simulated)
    over = np.maximum(pd.q_sim - pd.upper, pd.lower - pd.q_sim)
    checks.append(upper_bound("joint_range", np.max(over, axis=1), t, 0.0, "deg",
                              np.rad2deg(1.0), "largest excursion beyond a joint's range (negative: closest approach, inside)"))
    qd_plan = np.gradient(pd.q_plan, dt, axis=0, edge_order=2)
    qdd_plan = np.gradient(qd_plan, dt, axis=0)
    qd_sim = np.gradient(pd.q_sim, dt, axis=0)
    ratio_v = np.max(np.abs(qd_plan) / pd.vmax, axis=1)
    ratio_vs = np.max(np.abs(qd_sim) / pd.vmax, axis=1)
    ratio_a = np.max(np.abs(qdd_plan) / pd.amax, axis=1)
    v_all = np.maximum(np.abs(qd_plan), np.abs(qd_sim)) / pd.vmax
    checks.append(upper_bound("joint_speed", np.maximum(ratio_v, ratio_vs), t, 1.0, "ratio",
                              detail="max |qdot| / rated joint speed, planned and simulated"
                              + worst_joint(v_all, t, getattr(pd, "names", ()))))
    checks.append(upper_bound("joint_acceleration", ratio_a, t, 1.0, "ratio",
                              detail="max |qddot| / assumed acceleration limit, planned"
                              + worst_joint(np.abs(qdd_plan) / pd.amax, t,
                                            getattr(pd, "names", ()))))
    # at rest at both ends: the mean joint speed over the first and the last sample interval,
    # as a fraction of the joint's speed limit. A C2 start (q ~ c t^3) reads c dt^2, ~1e-5 of
    # the limit here; starting at weld speed, as the papers do, reads a good fraction of it
    if len(t) > 1:
        ends = np.abs(np.stack([pd.q_plan[1] - pd.q_plan[0], pd.q_plan[-1] - pd.q_plan[-2]]))
        rest_ratio = ends / dt / pd.vmax
        rest = float(rest_ratio.max())
        worst_t = float(t[0] if rest_ratio[0].max() >= rest_ratio[1].max() else t[-1])
    else:
        rest, worst_t = 0.0, float(t[0])
    checks.append(Check("rest_at_ends", bool(rest <= 0.01), rest, 0.01, "ratio", worst_t,
                        "joint speed over the first and last sample interval / speed limit"))

    # seam following, downhand and torch angles while welding
    tw, dev_p, down_p, torch_p = seam_errors(pd.geo_plan, pd)
    _, dev_s, down_s, torch_s = seam_errors(pd.geo_sim, pd)
    checks.append(upper_bound("planned_seam_deviation", dev_p, tw,
                              limits.max_planned_seam_deviation, "mm", 1e3))
    checks.append(upper_bound("seam_deviation", dev_s, tw, limits.max_seam_deviation, "mm", 1e3,
                              detail="simulated torch tip to seam point"))
    checks.append(upper_bound("downhand_deviation", np.maximum(down_s, down_p), tw,
                              limits.max_downhand_deviation, "deg", np.rad2deg(1.0),
                              detail="seam normal vs vertical, planned and simulated"))
    checks.append(upper_bound("torch_angle_deviation", np.maximum(torch_s, torch_p), tw,
                              limits.max_torch_angle_deviation, "deg", np.rad2deg(1.0),
                              detail="torch axis vs its set work/travel angles"))
    pass_metrics = {}
    if pd.passes is not None:
        from .passes import pass_offset_check

        chk, pass_metrics = pass_offset_check(pd)
        checks.append(chk)
    from .process import angle_table_checks, weave_checks

    more, more_metrics = angle_table_checks(pd, limits)
    checks += more
    more, weave_metrics, _ = weave_checks(pd)
    checks += more
    more_metrics.update(weave_metrics)
    nwarn = sum(warnings.values())
    checks.append(Check("mujoco_warnings", nwarn == 0, float(nwarn), 0.0, "count", None,
                        ", ".join(f"{k}: {v}" for k, v in warnings.items())))

    def mx(a: np.ndarray) -> float:
        return float(np.max(a)) if a.size else 0.0

    metrics = {
        "max_planned_seam_deviation_mm": mx(dev_p) * 1e3,
        "max_seam_deviation_mm": mx(dev_s) * 1e3,
        "max_downhand_deviation_deg": float(np.rad2deg(mx(np.maximum(down_s, down_p)))),
        "max_torch_angle_deviation_deg": float(np.rad2deg(mx(np.maximum(torch_s, torch_p)))),
        "max_joint_speed_ratio": float(max(ratio_v.max(), ratio_vs.max())),
        "max_joint_acceleration_ratio": float(ratio_a.max()),
        "min_clearance_mm": float(min_clear * 1e3),
        "collisions": [{"geoms": [c.geom1, c.geom2], "time_s": c.time, "depth_mm": c.depth * 1e3}
                       for c in contacts],
        "weld_time_s": float(len(tw) * dt),
        "pass_time_s": float(t[-1] - t[0]),
        **pass_metrics,
        **more_metrics,
    }
    return checks, metrics


def worst_joint(ratio: np.ndarray, t: np.ndarray, names: tuple[str, ...]) -> str:
    """"; worst: <joint> at <t> s" for per-joint ratios (N, n) (the joint and time of the
    largest), and where a ratio is over 1, the first time each joint goes over ("" if none)."""
    if not len(names) or ratio.size == 0:
        return ""
    i, j = np.unravel_index(int(np.nanargmax(ratio)), ratio.shape)
    text = f"; worst: {names[j]} at {t[i]:.2f} s"
    over = [f"{names[k]} from {t[np.flatnonzero(ratio[:, k] > 1.0)[0]]:.2f} s"
            for k in range(ratio.shape[1]) if np.any(ratio[:, k] > 1.0)]
    if over:
        text += "; over the limit: " + ", ".join(over)
    return text
