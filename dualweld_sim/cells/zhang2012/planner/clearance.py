"""Clearance probing: of tracks held against each other, and of r2's joint-space moves, with r1
in place or out of the way (``MoveProbe``).

``clearance(q (K, 12)) -> m`` is the smallest distance between bodies that must not touch over
the rows q (r1 joints 1-6 then r2 joints 1-6, rad).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from ....robots.arm import Arm
from ....planning.timing import line_move
from .context import PassContext
from .retreats import r1_retreat_poses

Clearance = Callable[[np.ndarray], float]

#: every how many samples a candidate branch is probed for clearance
CLEARANCE_STRIDE = 25
#: a joint-space move (return between arcs, return home, move to start) is accepted only if its
#: clearance, probed at every sample, stays at the limit plus this reserve (m)
MOVE_CLEARANCE_RESERVE = 1e-3
#: rows per clearance call when probing a move (probing stops at the first chunk below)
MOVE_PROBE_CHUNK = 50


def joint_path(q0: np.ndarray, q1: np.ndarray, ctx: PassContext) -> np.ndarray | None:
    """Samples (K, 12) rad, every ctx.dt, of the shortest jerk-limited rest-to-rest straight
    joint-space move q0 -> q1 (12,) within ctx's vm12, am12, jm12 (both ends included), or None
    if there is nothing to move. The planner probes and the pass plays these same samples."""
    return line_move(q0, q1, ctx.vm12, ctx.am12, ctx.jm12, ctx.dt)


def track_clearance(clearance: Clearance | None, q1: np.ndarray, q2: np.ndarray) -> float:
    """Clearance (m) along joint paths q1 of r1, q2 of r2 ((K, 6) rad, or a single (6,) row
    held still), every CLEARANCE_STRIDE-th row; infinite without a clearance probe."""
    if clearance is None:
        return np.inf
    q1, q2 = np.atleast_2d(q1), np.atleast_2d(q2)
    K = max(len(q1), len(q2))
    rows = np.hstack([np.broadcast_to(q1, (K, 6)), np.broadcast_to(q2, (K, 6))])
    return clearance(rows[::CLEARANCE_STRIDE] if K > CLEARANCE_STRIDE else rows)


def _move_in_space(qa: np.ndarray, qb: np.ndarray) -> bytes:
    """Key of the joint move qa -> qb (12,) rad up to whole turns of its start: qa wrapped
    into [-pi, pi) and the move qb - qa, both to 1e-9 rad (twin moves, same key)."""
    qa, qb = np.asarray(qa, float), np.asarray(qb, float)
    wrapped = qa - 2.0 * np.pi * np.floor((qa + np.pi) / (2.0 * np.pi))
    return np.concatenate([np.round(wrapped, 9), np.round(qb - qa, 9)]).tobytes()


def move_key(kind: str, q2a: np.ndarray, q2b: np.ndarray) -> tuple:
    """Hashable key of r2's joint-space move q2a -> q2b (6,) rad of the given kind."""
    return kind, np.asarray(q2a, float).tobytes(), np.asarray(q2b, float).tobytes()


class MoveProbe:
    """Probes r2's joint-space moves ("start": from the pass's home, "between": arcs, "home":
    back) at every sample, keeping the scene's clearance plus MOVE_CLEARANCE_RESERVE (m), and
    remembers each answer: r1 lifted (at ``lifted`` (6,) rad; at ``home1`` at the pass's ends),
    or, for ``retreat_ok``, r1 waiting out of the way at one of ``r1_retreat_poses``."""

    def __init__(self, ctx: PassContext, arm: Arm, clearance: Clearance, home1: np.ndarray,
                 lifted: np.ndarray):
        self.ctx, self.arm, self.clearance = ctx, arm, clearance
        self.home1, self.lifted = home1, lifted
        self.limit = ctx.min_clearance + MOVE_CLEARANCE_RESERVE
        self.plain_ok: dict[tuple, bool] = {}
        self.retreats: dict[tuple, np.ndarray] = {}
        self._retreat_poses: list[np.ndarray] | None = None
        self._paths: dict[bytes, bool] = {}

    def path_ok(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        """Whether the joint move qa -> qb (12,) rad (``joint_path``) keeps the limit at every
        sample. Answered once per move in space: the same move between 2 pi twins of its ends
        (every sample a twin: the same clearance) reuses the answer."""
        key = _move_in_space(qa, qb)
        if key in self._paths:
            return self._paths[key]
        self._paths[key] = ok = self._probe_path(qa, qb)
        return ok

    def _probe_path(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        path = joint_path(qa, qb, self.ctx)
        if path is None:
            return True
        for i in range(0, len(path), MOVE_PROBE_CHUNK):
            if self.clearance(path[i:i + MOVE_PROBE_CHUNK]) < self.limit:
                return False
        return True

    def r1_ends(self, kind: str) -> tuple[np.ndarray, np.ndarray]:
        """r1's joints (6,) rad at the start and the end of a move of this kind."""
        return (self.home1 if kind == "start" else self.lifted), \
            (self.home1 if kind == "home" else self.lifted)

    def move_ok(self, kind: str, q2a: np.ndarray, q2b: np.ndarray) -> bool:
        """Whether r2's move q2a -> q2b, r1 moving between its ends (``r1_ends``) at the same
        time, keeps the limit at every sample."""
        q1a, q1b = self.r1_ends(kind)
        ok = self.path_ok(np.concatenate([q1a, q2a]), np.concatenate([q1b, q2b]))
        self.plain_ok[move_key(kind, q2a, q2b)] = ok
        return ok

    def retreat_poses(self) -> list[np.ndarray]:
        """``r1_retreat_poses`` for this pass, worked out when first asked."""
        if self._retreat_poses is None:
            self._retreat_poses = r1_retreat_poses(self.ctx, self.arm, self.home1, self.lifted)
        return self._retreat_poses

    def retreat_ok(self, kind: str, q2a: np.ndarray, q2b: np.ndarray) -> bool:
        """Whether r2's move q2a -> q2b keeps the limit at every sample with r1 out of the
        way: r1 moves from its pose at the move's start to a retreat pose (r2 still), r2 moves,
        r1 moves on to its pose at the move's end (r2 still); each a ``joint_path`` move. The
        first retreat pose that clears is remembered for the move."""
        q1a, q1b = self.r1_ends(kind)
        for R in self.retreat_poses():
            if np.allclose(R, q1a) and np.allclose(R, q1b):
                continue  # r1 would not move: that is the plain move
            if self.path_ok(np.concatenate([R, q2a]), np.concatenate([R, q2b])) and \
                    self.path_ok(np.concatenate([q1a, q2a]), np.concatenate([R, q2a])) and \
                    self.path_ok(np.concatenate([R, q2b]), np.concatenate([q1b, q2b])):
                self.retreats[move_key(kind, q2a, q2b)] = R
                return True
        return False

    def retreat_for(self, kind: str, q2a: np.ndarray, q2b: np.ndarray) -> np.ndarray | None:
        """r1's retreat pose (6,) rad for r2's move q2a -> q2b if the plain move was probed and
        refused and a retreat accepted, else None (the move is made plainly)."""
        key = move_key(kind, q2a, q2b)
        return self.retreats.get(key) if not self.plain_ok.get(key, True) else None
