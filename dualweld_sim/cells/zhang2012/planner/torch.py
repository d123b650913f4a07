"""r1's motion for each weld arc: the approach (the torch lowered from its lifted pose onto the
seam start), the weld (held still at the spot, or, with an angle table, turned about the tip to
the table's angles sample by sample) and the retract (lifted back to the same lifted pose).

The approach and retract follow ``context.lift_path`` (the tip on the straight line along the
lifted torch's axis); their timing is ruckig's jerk-limited profile along that fixed path
(``planning.timing.path_profile``: the tip at most ``[motion] approach_speed_mm_s``, r1's joints
within the transition speeds, ``max_accel`` and ``max_jerk``, at rest at both ends); the joints
are the IK solution tracked along the path from the branch ``choose_r1_branch`` chose, so the
path is the one probed for clearance. Joints (K, 6) rad, poses in R1.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ....planning.plan import PlanFailure
from ....planning.timing import path_profile
from ....robots.arm import Arm
from .context import PassContext, WeldArc, lift_path, lift_sigma
from .tracks import BRANCH_JUMP_FACTOR


@dataclass(frozen=True)
class R1Arc:
    """r1's joints (rad) for one weld arc: approach (n_a, 6) lifted -> weld start, weld (n, 6)
    one row per weld sample, retract (n_r, 6) weld end -> lifted; every dt s."""

    approach: np.ndarray
    weld: np.ndarray
    retract: np.ndarray


def _track(arm: Arm, T: np.ndarray, q0: np.ndarray, ctx: PassContext) -> tuple[np.ndarray, int]:
    """r1 tracked along flange poses T (K, 4, 4) from q0 (6,): (joints (K, 6), the first
    sample that is unreachable or jumps by more than BRANCH_JUMP_FACTOR x the speed limit
    in one dt, or -1)."""
    res = arm.track(T, q0)
    bad = np.flatnonzero(~res.ok)
    if len(bad):
        return res.q, int(bad[0])
    jump = np.flatnonzero(res.max_step > BRANCH_JUMP_FACTOR * ctx.vmax.max() * ctx.dt)
    return res.q, int(jump[0]) if len(jump) else -1


def _cause(arm: Arm, q: np.ndarray, i: int, ctx: PassContext) -> str:
    """Why r1's tracked joints q (K, 6) fail at sample i: "reach" (no in-range solution), or
    the joint that would have to move fastest there ("joint_speed r1/joint<j>")."""
    if i == 0 or i >= len(q) or not np.all(np.isfinite(q[i])):
        return "reach"
    j = int(np.argmax(np.abs(q[i] - q[i - 1]) / arm.limits.max_speed))
    return f"joint_speed r1/joint{j + 1}"


def _timed_lift(ctx: PassContext, arm: Arm, T_spot: np.ndarray, q_top: np.ndarray
                ) -> tuple[np.ndarray, int]:
    """The approach onto the tip pose T_spot (4, 4, R1) from the lifted joints q_top (6,),
    timed by ruckig along the path: (joints (K, 6) every dt, lifted -> spot; failing sample
    or -1)."""
    sigma = lift_sigma(ctx.lift)
    geo, bad = _track(arm, lift_path(ctx.T_R1_T1, T_spot, ctx.lift, ctx.T_E1_T1, sigma), q_top,
                      ctx)
    if bad >= 0:
        return geo, bad
    prof = path_profile(geo, ctx.vm12[:6], ctx.am12[:6], ctx.jm12[:6], ctx.dt,
                        v_path=ctx.approach_speed / ctx.lift)
    return _track(arm, lift_path(ctx.T_R1_T1, T_spot, ctx.lift, ctx.T_E1_T1, prof.s), q_top, ctx)


def r1_arcs(ctx: PassContext, arm: Arm, q_top: np.ndarray
            ) -> tuple[list[R1Arc], PlanFailure | None]:
    """r1's approach, weld and retract for each of ctx.arcs from the lifted joints q_top (6,)
    (the chosen branch); the arcs planned and the failure that stopped them (None)."""
    out: list[R1Arc] = []
    for arc in ctx.arcs:
        T0 = arc.tip_at(0, ctx)
        T1 = arc.tip_at(len(arc.frames.s) - 1, ctx)
        app, bad = _timed_lift(ctx, arm, T0, q_top)
        if bad >= 0:
            return out, _failure(ctx, arc, f"approach_arc{arc.k}", 0.0,
                                 "cannot lower the torch onto the seam start")
        if arc.T_R1_T1 is None:
            weld = np.tile(app[-1], (len(arc.frames.s), 1))
        else:
            weld, bad = _track(arm, arc.T_R1_T1 @ np.linalg.inv(ctx.T_E1_T1), app[-1], ctx)
            if bad >= 0:
                cause = _cause(arm, weld, bad, ctx)
                return out, _failure(ctx, arc, f"weld_arc{arc.k}", bad * ctx.dt,
                                     f"cannot turn the torch as the angle table says at s = "
                                     f"{arc.frames.s[bad] * 1e3:.1f} mm ({cause})",
                                     cause.split()[0])
        ret, bad = _timed_lift(ctx, arm, T1, q_top)
        if bad >= 0 or np.abs(ret[-1] - weld[-1]).max() > 1e-6:
            return out, _failure(ctx, arc, f"retract_arc{arc.k}", 0.0,
                                 "cannot lift the torch from the seam end back to its lifted "
                                 "pose on the same branch")
        out.append(R1Arc(app, weld, ret[::-1]))
    return out, None


def _failure(ctx: PassContext, arc: WeldArc, segment: str, t: float, what: str,
             cause: str = "reach") -> PlanFailure:
    """r1's failure in ``segment`` at t (s into the arc's weld)."""
    return PlanFailure(t, segment, cause, "r1", f"the torch robot {what} of arc {arc.k}")
