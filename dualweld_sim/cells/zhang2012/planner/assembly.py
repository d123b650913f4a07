"""Assembly of the planned pass from its segments, every segment from rest to rest:

    move_to_start, then per arc k: return_before_arc<k> (not before arc 1), approach_arc<k>,
    weld_arc<k>, retract_arc<k>; then return_home. A move of r2 that clears only with r1 out of
    the way is r1_retreat_<tag>, the move, r1_return_<tag>.

Joints (N, 12) rad, r1 then r2; times in s from the start of the pass.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from .clearance import joint_path
from .context import PassContext, WeldArc, process_fields
from ....planning.plan import Plan, Segment
from ....planning.timing import round_up
from .result import zhang_plan
from .torch import R1Arc

#: r1's retreat pose (6,) rad for r2's move (kind, q2 from, q2 to), or None to move plainly
RetreatFor = Callable[[str, np.ndarray, np.ndarray], "np.ndarray | None"]


class _Builder:
    """Accumulates samples of consecutive segments, sharing boundary samples."""

    def __init__(self, dt: float, q0: np.ndarray):
        self.dt = dt
        self.q: list[np.ndarray] = [q0[None, :]]
        self.widx: list[np.ndarray] = [np.array([-1])]
        self.segments: list[Segment] = []
        self.n = 1

    @property
    def last(self) -> np.ndarray:
        return self.q[-1][-1]

    def add(self, name: str, q: np.ndarray, welding: bool = False,
            widx: np.ndarray | None = None, dwell: bool = False) -> None:
        """Append a segment whose first sample equals the current last sample; a dwell is
        arc-on at rest (welding in the segment list, no seam samples of its own)."""
        q = np.asarray(q)
        i0 = self.n - 1
        self.q.append(q[1:])
        w = np.full(len(q), -1) if widx is None else np.asarray(widx)
        if welding:
            self.widx[-1] = self.widx[-1].copy()
            self.widx[-1][-1] = w[0]
        self.widx.append(w[1:])
        self.n += len(q) - 1
        self.segments.append(Segment(name, i0, self.n - 1, i0 * self.dt, (self.n - 1) * self.dt,
                                     welding or dwell, dwell))

    def hold(self, name: str, duration: float) -> None:
        """Append a dwell: the last sample held for ``duration`` (s, rounded up to samples;
        nothing for 0)."""
        if duration > 0.0:
            n = int(round(round_up(duration, self.dt) / self.dt))
            self.add(name, np.tile(self.last, (n + 1, 1)), dwell=True)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.concatenate(self.q)
        return np.arange(len(q)) * self.dt, q, np.concatenate(self.widx)


def _joint_move(b: _Builder, ctx: PassContext, name: str, target: np.ndarray) -> None:
    """Append the jerk-limited straight joint-space move of both robots from the last sample to
    target (12,) within ctx's move limits (nothing if there is nothing to move): the samples
    ``MoveProbe`` probed."""
    path = joint_path(b.last, target, ctx)
    if path is not None:
        b.add(name, path)


def _r2_move(b: _Builder, ctx: PassContext, retreat_for: RetreatFor | None, name: str,
             tag: str, kind: str, q1b: np.ndarray, q2b: np.ndarray) -> None:
    """r2's joint-space move to q2b (6,), r1 ending at q1b (6,): together (plain), or, where
    ``retreat_for`` gives r1 a retreat pose for the move, r1 to it, r2's move, r1 on to q1b."""
    q2a = b.last[6:].copy()
    R = retreat_for(kind, q2a, q2b) if retreat_for is not None else None
    if R is None:
        _joint_move(b, ctx, name, np.concatenate([q1b, q2b]))
        return
    _joint_move(b, ctx, f"r1_retreat_{tag}", np.concatenate([R, q2a]))
    _joint_move(b, ctx, name, np.concatenate([R, q2b]))
    _joint_move(b, ctx, f"r1_return_{tag}", np.concatenate([q1b, q2b]))


def _weld_arc(b: _Builder, arc: WeldArc, r1: R1Arc, q2: np.ndarray, offset: int
              ) -> np.ndarray:
    """Append arc k's approach (r1 along r1.approach, lifted -> weld), weld (r1 along r1.weld,
    r2 along q2 (n, 6), seam samples offset.. in the plan's seam arrays) and retract, with the
    arc's start and crater dwell (``start_dwell_arc<k>``, ``crater_dwell_arc<k>``) around the
    weld; the weld's sample times (n,) s."""
    k = arc.k
    b.add(f"approach_arc{k}", np.hstack([r1.approach, np.tile(q2[0], (len(r1.approach), 1))]))
    b.hold(f"start_dwell_arc{k}", arc.start_dwell)
    widx = offset + np.arange(len(q2))
    i_start = b.n - 1
    b.add(f"weld_arc{k}", np.hstack([r1.weld, q2]), welding=True, widx=widx)
    b.hold(f"crater_dwell_arc{k}", arc.crater_dwell)
    b.add(f"retract_arc{k}", np.hstack([r1.retract, np.tile(q2[-1], (len(r1.retract), 1))]))
    return (i_start + np.arange(len(q2))) * b.dt


def assemble(ctx: PassContext, torch: list[R1Arc], tracks: list[np.ndarray],
             home1: np.ndarray, retreat_for: RetreatFor | None, notes: list[str]) -> Plan:
    """The whole pass: r1 along torch[n] (approach, weld, retract) for arc n, r2 along
    tracks[n] (n_k, 6) for arc n, both from and back to home (home1 (6,); r2's the scene's or
    arc 1's start); r2's moves with r1 out of the way where ``retreat_for`` says so."""
    home2 = ctx.home2 if ctx.home2 is not None else tracks[0][0]
    q_top = torch[0].approach[0]  # r1 lifted
    b = _Builder(ctx.dt, np.concatenate([home1, home2]))
    if ctx.home2 is not None:
        _r2_move(b, ctx, retreat_for, "move_to_start", "start", "start", q_top, tracks[0][0])
    else:
        _joint_move(b, ctx, "move_to_start", np.concatenate([q_top, tracks[0][0]]))
    seam_time, offset = [], 0
    for arc, r1, q2 in zip(ctx.arcs, torch, tracks):
        if arc.k != ctx.arcs[0].k:
            _r2_move(b, ctx, retreat_for, f"return_before_arc{arc.k}", f"before_arc{arc.k}",
                     "between", q_top, q2[0])
        seam_time.append(_weld_arc(b, arc, r1, q2, offset))
        offset += len(q2)
    _r2_move(b, ctx, retreat_for, "return_home", "home", "home", home1, home2)
    t, q, widx = b.arrays()
    arcs = ctx.arcs[:len(tracks)]
    return zhang_plan(**process_fields(ctx, arcs),t=t, q=q, segments=b.segments, weld_index=widx,
                      seam_p=np.concatenate([a.frames.p for a in arcs]),
                      seam_t=np.concatenate([a.frames.t for a in arcs]),
                      seam_n=np.concatenate([a.frames.n for a in arcs]),
                      seam_time=np.concatenate(seam_time), T_R1_T1=ctx.T_R1_T1,
                      torch_angles=ctx.angles, spot=ctx.spot, failure=None, notes=notes,
                      arcs=arcs)
