"""The coordinated welding pass of the Zhang & Ouyang cell: r1 holds the torch, r2 the pipe.

Sequence (every segment starts and ends at rest, so the whole pass is C2 in every joint):

    approach  r1 lowers the torch along its axis from ``lift`` above the start to the spot
    weld_arcK r2 carries the seam under the fixed torch, seam point at the spot, normal up
    retract   r1 lifts the torch along its axis
    return    r2 turns the part back to the untwisted start (Fig. 11's return to start)
    ...       approach / weld / retract for the next arc, then r2 returns home
    r1_retreat / r1_return  only where r2's move clears no other way: r1 moves out of the way
              (home, a base turn, a further lift) before r2's move and back after it

All poses in R1 (world), metres, radians; times in s from the start of the pass. The steps live
in the modules of this package, one job each; their public names are re-exported here.

``context`` resolves the scene into the quantities the steps read (``PassContext``), ``tracks``
chooses r1's branch and r2's tracks, ``clearance`` probes tracks and joint-space moves,
``retreats`` lists where r1 may wait while r2 moves, ``failure`` says why planning stopped and
``assembly`` strings the segments together. :func:`plan_pass` (here) runs them.
"""
from __future__ import annotations

import logging
from typing import Callable

import numpy as np

from ....robots.arm import Arm
from ..scene import ZhangScene as Scene
from .assembly import _Builder, assemble
from .clearance import CLEARANCE_STRIDE, MOVE_CLEARANCE_RESERVE, MOVE_PROBE_CHUNK, \
    MoveProbe, joint_path
from .context import PassContext, WeldArc, _flange2_targets, pass_context, seam_model
from .failure import SINGULAR_SIN5, _jump_cause, _partial_welds, failed_plan, \
    r1_failure, r2_failure
from ....planning.plan import Plan, PlanFailure, Segment
from .result import ZhangPlanDetail
from .retreats import RETREAT_EXTRA, RETREAT_TURNS_DEG
from .tracks import BRANCH_JUMP_FACTOR, LENGTH_QUANTUM, MAX_MOVE_PROBES, RATIO_RTOL, \
    TrackChoice, TrackOption, _margin, _track_score, choose_r1_branch, choose_tracks, \
    r2_track_options, ratio_classes

__all__ = [
    "BRANCH_JUMP_FACTOR", "CLEARANCE_STRIDE", "LENGTH_QUANTUM", "MAX_MOVE_PROBES",
    "MOVE_CLEARANCE_RESERVE", "MOVE_PROBE_CHUNK", "RATIO_RTOL", "RETREAT_EXTRA",
    "RETREAT_TURNS_DEG", "SINGULAR_SIN5", "PassContext", "Plan",
    "ZhangPlanDetail", "PlanFailure", "Segment",
    "TrackChoice", "TrackOption", "WeldArc", "_Builder", "_flange2_targets", "_jump_cause",
    "_margin", "_partial_welds", "_track_score", "choose_tracks", "joint_path", "plan_pass",
    "ratio_classes", "seam_model",
]

log = logging.getLogger(__name__)


def plan_pass(scene: Scene, arm: Arm,
              clearance: Callable[[np.ndarray], float] | None = None,
              arm2: Arm | None = None, retreats: bool = True) -> Plan:
    """Plan the coordinated pass of ``scene`` for r1 = ``arm`` (the torch) and r2 = ``arm2``
    (the part; default a second ``arm``).

    ``clearance(q (K, 12)) -> m`` measures the smallest distance between bodies that must not
    touch; with it, IK branches are chosen collision-free first (Zhang & Ouyang's second
    selection rule), the joint-space moves between the arcs and home included (probed at every
    sample, ``choose_tracks``), then by speed, joint motion and joint-limit margin. Only if no
    combination's moves all clear with r1 lifted, a move may be made with r1 out of the way
    (``r1_retreat_<tag>``, the move, ``r1_return_<tag>``; see ``RETREAT_TURNS_DEG``).
    ``retreats=False`` leaves that last resort out (an option of the placement search): a
    plan whose plain moves all clear is the same either way.
    """
    arm2 = arm if arm2 is None else arm2
    ctx = pass_context(scene, arm, arm2)
    notes: list[str] = []
    r1 = choose_r1_branch(ctx, arm, clearance, arm2)
    if r1 is None:
        return _failed(ctx, r1_failure(ctx, arm), notes)
    if not r1.clear:
        notes.append("no torch-robot branch keeps the clearance; taking the farthest from limits")
    q1_app = r1.q  # (n_app, 6) lifted -> weld pose
    home1 = ctx.home1 if ctx.home1 is not None else q1_app[0]
    # r2: per arc, every start configuration whose track is continuous; the combination is
    # chosen as a whole (choose_tracks), every joint-space move probed with the torch lifted
    options = r2_track_options(ctx, arm2, clearance, q1_app[-1])
    if len(options) < len(ctx.arcs):
        failure, partial = r2_failure(ctx, arm2, scene.seam_index)
        return _failed(ctx, failure, notes, q1_app[-1], partial)
    moves = MoveProbe(ctx, arm, clearance, home1, q1_app[0]) if clearance is not None else None
    choice = choose_tracks(options, arm2.weights, ctx.home2,
                           moves.move_ok if moves is not None else None,
                           alt_ok=moves.retreat_ok if moves is not None and retreats else None)
    if choice.alt:
        notes.append("some joint-space move of the part robot keeps the clearance only with "
                     "the torch robot out of the way (r1_retreat_* / r1_return_* segments)")
    if not choice.moves_clear:
        notes.append("no choice of part-robot branches keeps the clearance on every "
                     f"joint-space move ({choice.probed} probed); taking the shortest")
    tracks = [options[n][i].q for n, i in enumerate(choice.index)]
    return assemble(ctx, q1_app, tracks, home1, moves.retreat_for if choice.alt else None,
                    notes)


def _failed(ctx: PassContext, failure: PlanFailure, notes: list[str],
            q1_weld: np.ndarray | None = None, partial: list | None = None) -> Plan:
    """Log ``failure`` and return its plan (``failure.failed_plan``)."""
    log.warning("planning failed: %s", failure.detail)
    return failed_plan(ctx, failure, notes, q1_weld, partial or [])
