"""Why planning stopped: the failing robot, segment, time (s) and cause, and the plan that is
returned then (the welds tracked up to an r2 failure). Joints in rad, times in s."""
from __future__ import annotations

import numpy as np

from ....robots.arm import Arm
from .context import PassContext
from ....planning.plan import Plan, PlanFailure, Segment
from .result import zhang_plan
from .tracks import BRANCH_JUMP_FACTOR

#: |sin(theta5)| below which a jump in the path is put down to the wrist singularity
SINGULAR_SIN5 = 0.05


def _partial_welds(q1: np.ndarray, partial: list[tuple[int, np.ndarray]], dt: float
                   ) -> tuple[np.ndarray, np.ndarray, list[Segment]]:
    """Times (N,), joints (N, 12) and segments of the weld arcs tracked before a failure, r1
    holding the torch at the spot (q1); time counts welding only, as the failure's time does."""
    rows = [np.hstack([np.tile(q1, (len(q2), 1)), q2]) for _, q2 in partial if len(q2)]
    if not rows:
        return np.zeros(1), np.zeros((1, 12)), []
    q = np.concatenate(rows)
    segments, i0 = [], 0
    for k, q2 in partial:
        if len(q2):
            i1 = i0 + len(q2) - 1
            segments.append(Segment(f"weld_arc{k}", i0, i1, i0 * dt, i1 * dt, True))
            i0 = i1 + 1
    return np.arange(len(q)) * dt, q, segments


def _jump_cause(res, i: int) -> str:
    """Why the tracked path jumps at sample i: the wrist singularity (theta5 near 0 or pi just
    before or at the jump), a change of closed-form branch, or a joint that has to move
    faster than the limit on the same branch."""
    s5 = np.abs(np.sin(res.q[max(i - 1, 0):i + 1, 4]))
    if np.any(s5 < SINGULAR_SIN5):
        return "singularity"
    if i > 0 and res.branch[i] != res.branch[i - 1]:
        return "branch_jump"
    return "joint_speed"


def _reach_cause(arm: Arm, T: np.ndarray) -> str:
    """Why there is no usable IK solution for flange pose T: "reach" if no closed-form branch
    reaches it, else "joint_range"."""
    return "reach" if not arm.ik_branches(T)[1].any() else "joint_range"


def r1_failure(ctx: PassContext, arm: Arm) -> PlanFailure:
    """r1 has no usable branch holding the torch at the spot."""
    return PlanFailure(0.0, "approach", _reach_cause(arm, ctx.T_weld1), "r1",
                       "the torch robot cannot hold the torch at the welding spot "
                       f"{np.round(ctx.spot.position * 1e3, 1).tolist()} mm with roll "
                       f"{np.rad2deg(ctx.angles.roll):.1f} deg")


def _tracked_until(arm: Arm, targets: np.ndarray, q0: np.ndarray, ctx: PassContext
                   ) -> tuple[int | None, str, np.ndarray]:
    """r2 tracked along ``targets`` from q0 (6,): (the first failing sample, or None if the
    whole arc tracks within BRANCH_JUMP_FACTOR of the speed limit; its cause; the joints
    (i, 6) tracked before it, or all of them)."""
    res = arm.track(targets, q0)
    bad = np.flatnonzero(~res.ok)
    if len(bad):
        i = int(bad[0])
        return i, _reach_cause(arm, targets[i]), res.q[:i]
    jump = np.flatnonzero(res.max_step > BRANCH_JUMP_FACTOR * ctx.vmax.max() * ctx.dt)
    if not len(jump):
        return None, "", res.q
    i = int(jump[0])
    return i, _jump_cause(res, i), res.q[:i]


def r2_failure(ctx: PassContext, arm: Arm, seam_index: int
               ) -> tuple[PlanFailure, list[tuple[int, np.ndarray]]]:
    """The first arc and time (weld time only) at which r2 fails, tracking every arc from the
    nearest-to-zero solution at arc 1's start, and the r2 joints tracked up to it per arc."""
    sols = arm.ik(ctx.arcs[0].targets[0], q_ref=np.zeros(6))
    t_off = 0.0
    partial: list[tuple[int, np.ndarray]] = []  # (arc, r2 joints tracked up to the failure)
    for arc in ctx.arcs:
        if len(sols) == 0:
            i, cause = 0, _reach_cause(arm, arc.targets[0])
        else:
            i, cause, q2 = _tracked_until(arm, arc.targets, sols[0], ctx)
            partial.append((arc.k, q2))
            if i is None:
                t_off += len(arc.targets) * ctx.dt
                continue
        return PlanFailure(
            t_off + i * ctx.dt, f"weld_arc{arc.k}", cause, "r2",
            f"the part robot cannot bring seam {seam_index} arc {arc.k} at "
            f"s = {arc.frames.s[i] * 1e3:.1f} mm to the spot downhand ({cause})"), partial
    return PlanFailure(0.0, "weld_arc1", "joint_speed", "r2",
                       "every start configuration exceeds the joint speed limits"), partial


def failed_plan(ctx: PassContext, failure: PlanFailure, notes: list[str],
                q1_weld: np.ndarray | None = None,
                partial: list[tuple[int, np.ndarray]] = ()) -> Plan:
    """The plan returned on ``failure``: for a weld arc's failure with r1 at q1_weld (6,), the
    welds as tracked up to it (weld time only), else a single sample at zero. The seam is
    the whole seam of the pass (every arc, work frame), so the view shows what was to be
    welded; weld_index marks the samples tracked, seam_time is NaN where nothing welded."""
    t, q, segments = np.zeros(1), np.zeros((1, 12)), []
    if failure.segment.startswith("weld_arc") and q1_weld is not None:
        t, q, segments = _partial_welds(q1_weld, list(partial), ctx.dt)
    arcs = list(ctx.arcs)
    start = dict(zip((a.k for a in arcs),
                     np.cumsum([0] + [len(a.frames.p) for a in arcs[:-1]]).tolist()))
    weld_index = np.full(len(t), -1)
    seam_time = np.full(sum(len(a.frames.p) for a in arcs), np.nan)
    for seg in segments:
        k = int(seg.name.removeprefix("weld_arc"))
        rows = np.arange(seg.i0, seg.i1 + 1)
        weld_index[rows] = start[k] + np.arange(len(rows))
        seam_time[weld_index[rows]] = t[rows]
    seam = [np.concatenate([getattr(a.frames, c) for a in arcs]) if arcs else np.zeros((0, 3))
            for c in ("p", "t", "n")]
    return zhang_plan(t=t, q=q, segments=segments, weld_index=weld_index, seam_p=seam[0],
                      seam_t=seam[1], seam_n=seam[2], seam_time=seam_time,
                      T_R1_T1=ctx.T_R1_T1, torch_angles=ctx.angles, spot=ctx.spot,
                      failure=failure, notes=notes)
