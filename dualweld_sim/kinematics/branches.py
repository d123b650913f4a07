"""Choosing among IK solutions: joint-range filtering, +-2pi twins, and branch tracking on a path."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: a joint value this close (rad) outside its range is taken as on the limit
LIMIT_TOL = 1e-9


def in_range(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """True where every joint of q (..., n) lies within [lower, upper] (with LIMIT_TOL)."""
    return np.all((q >= lower - LIMIT_TOL) & (q <= upper + LIMIT_TOL), axis=-1)


def expand_twins(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Every in-range joint vector q + 2pi k (k per joint in {-1, 0, 1}) of solutions q (m, n).

    A joint whose range is wider than 360 deg reaches the same pose at q_j and q_j +- 2pi, and a
    range not centred on 0 (Table 1's joint 3: -70..220 deg) may only hold q_j + 2pi.
    Returns (k, n), values within LIMIT_TOL of a limit clipped onto it.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    shifts = 2.0 * np.pi * np.array([-1.0, 0.0, 1.0])
    out = []
    for row in q:
        cand = row[:, None] + shifts  # (n, 3)
        ok = (cand >= lower[:, None] - LIMIT_TOL) & (cand <= upper[:, None] + LIMIT_TOL)
        per_joint = [np.clip(cand[j][ok[j]], lower[j], upper[j]) for j in range(len(row))]
        if any(len(v) == 0 for v in per_joint):
            continue
        grids = np.meshgrid(*per_joint, indexing="ij")
        out.append(np.stack([g.ravel() for g in grids], axis=-1))
    if not out:
        return np.empty((0, q.shape[-1]))
    return np.concatenate(out, axis=0)


def unique_rows(q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Drop joint vectors that repeat another within tol (rad); keeps first occurrences."""
    keep: list[int] = []
    for i in range(len(q)):
        if all(np.max(np.abs(q[i] - q[j])) > tol for j in keep):
            keep.append(i)
    return q[keep]


def nearest_twin(q: np.ndarray, ref: np.ndarray, lower: np.ndarray, upper: np.ndarray
                 ) -> np.ndarray:
    """Per joint, the in-range value among q, q +- 2pi nearest to ref (q (..., n), ref (n,) or (..., n)).

    Values out of range for all three shifts are left as the k = 0 value.
    """
    cand = q[..., None] + 2.0 * np.pi * np.array([-1.0, 0.0, 1.0])
    ok = (cand >= lower[:, None] - LIMIT_TOL) & (cand <= upper[:, None] + LIMIT_TOL)
    dist = np.where(ok, np.abs(cand - np.asarray(ref)[..., None]), np.inf)
    k = np.argmin(dist, axis=-1)
    best = np.take_along_axis(cand, k[..., None], axis=-1)[..., 0]
    return np.where(np.isfinite(np.min(dist, axis=-1)), np.clip(best, lower, upper), q)


@dataclass(frozen=True)
class TrackResult:
    """A joint path chosen along a pose sequence.

    q: (N, n) rad; branch: (N,) index of the closed-form branch used (-1 where none reached);
    ok: (N,) True where an in-range solution existed; max_step: (N,) largest |dq| (rad) from the
    previous sample (0 at the first).
    """

    q: np.ndarray
    branch: np.ndarray
    ok: np.ndarray
    max_step: np.ndarray

    def row(self, c: int) -> "TrackResult":
        """Track c of a result computed for several starts at once."""
        return TrackResult(self.q[c], self.branch[c], self.ok[c], self.max_step[c])


def track(solutions: np.ndarray, valid: np.ndarray, q_start: np.ndarray, weights: np.ndarray,
          lower: np.ndarray, upper: np.ndarray) -> TrackResult:
    """Pick per sample the solution nearest (weighted) to the previous sample's joints.

    ``solutions`` (N, m, n) and ``valid`` (N, m) are the closed-form branches of each sample;
    twins are taken per joint as the nearest in-range value, so a joint never wraps through
    +-180 deg when its range allows it to continue. Where no solution is valid the previous joints
    are held and ``ok`` is False. ``q_start`` (n,) gives one track; (C, n) gives C tracks at once
    (every TrackResult field then has a leading axis C).
    """
    q_start = np.asarray(q_start, dtype=float)
    single = q_start.ndim == 1
    prev = np.atleast_2d(q_start)                      # (C, n)
    C = prev.shape[0]
    N, m, n = solutions.shape
    q = np.empty((C, N, n))
    branch = np.full((C, N), -1)
    ok = np.zeros((C, N), dtype=bool)
    step = np.zeros((C, N))
    rows = np.arange(C)
    for i in range(N):
        cand = nearest_twin(solutions[i][None, :, :], prev[:, None, :], lower, upper)  # (C, m, n)
        good = valid[i][None, :] & in_range(cand, lower, upper)
        cost = np.where(good, np.sum(weights * np.abs(cand - prev[:, None, :]), axis=-1), np.inf)
        b = np.argmin(cost, axis=1)
        found = np.isfinite(cost[rows, b])
        new = np.where(found[:, None], cand[rows, b], prev)
        q[:, i] = new
        branch[:, i] = np.where(found, b, -1)
        ok[:, i] = found
        if i:
            step[:, i] = np.max(np.abs(new - prev), axis=-1)
        prev = new
    if single:
        return TrackResult(q=q[0], branch=branch[0], ok=ok[0], max_step=step[0])
    return TrackResult(q=q, branch=branch, ok=ok, max_step=step)
