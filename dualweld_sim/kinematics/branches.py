"""Choosing among IK solutions: joint-range filtering, +-2pi twins, and branch tracking on a path."""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

log = logging.getLogger(__name__)

#: a joint value this close (rad) outside its range is taken as on the limit
LIMIT_TOL = 1e-9
#: tracking from many starts that runs longer than this (s) reports progress every PROGRESS_S
PROGRESS_S = 5.0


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


#: above this many rows unique_rows compares in blocks (the pairwise table would be large)
_UNIQUE_BLOCK = 1024


def unique_rows(q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Drop joint vectors that repeat another within tol (rad); keeps first occurrences.

    Row i is dropped iff an earlier kept row is within tol of it (max abs difference). The
    pairwise comparison is one numpy operation (an arm with +-360 deg on every joint has 512
    twins of its 8 branches); only rows that have an earlier close row are then visited in
    order to apply the rule exactly.
    """
    q = np.asarray(q, dtype=float)
    k = len(q)
    if k < 2:
        return q
    earlier = np.zeros((k, k), dtype=bool)
    for a in range(0, k, _UNIQUE_BLOCK):
        blk = q[a:a + _UNIQUE_BLOCK]
        earlier[a:a + _UNIQUE_BLOCK] = np.max(np.abs(blk[:, None, :] - q[None, :, :]),
                                              axis=-1) <= tol
    earlier = np.tril(earlier, -1)
    keep = np.ones(k, dtype=bool)
    for i in np.flatnonzero(earlier.any(axis=1)):
        if np.any(earlier[i] & keep):
            keep[i] = False
    return q[keep]


def nearest_twin(q: np.ndarray, ref: np.ndarray, lower: np.ndarray, upper: np.ndarray
                 ) -> np.ndarray:
    """Per joint, the in-range value among q, q +- 2pi nearest to ref (q (..., n), ref (n,) or (..., n)).

    Values out of range for all three shifts are left as the k = 0 value.
    """
    q = np.asarray(q, dtype=float)
    ref = np.asarray(ref, dtype=float)
    lo, hi = lower - LIMIT_TOL, upper + LIMIT_TOL
    two_pi = 2.0 * np.pi
    # the three twins q - 2 pi, q, q + 2 pi (as q + shift, shift = 2 pi * (-1, 0, 1))
    best, d_best, any_ok = None, None, None
    for shift in (-two_pi, 0.0 * two_pi, two_pi):
        c = q + shift
        ok = (c >= lo) & (c <= hi)
        d = np.where(ok, np.abs(c - ref), np.inf)
        if best is None:
            best, d_best, any_ok = c, d, ok
        else:
            better = d < d_best  # ties keep the earlier twin (argmin's first minimum)
            best = np.where(better, c, best)
            d_best = np.where(better, d, d_best)
            any_ok = any_ok | ok
    return np.where(any_ok, np.clip(best, lower, upper), q)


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


#: speculative tracking: first and largest number of samples verified in one batch
_SPEC_MIN, _SPEC_MAX = 16, 4096
_SHIFTS = 2.0 * np.pi * np.array([-1.0, 0.0, 1.0])


def _choose(sol: np.ndarray, valid: np.ndarray, prev: np.ndarray, weights: np.ndarray,
            lower: np.ndarray, upper: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tracking rule for a batch of samples, each with its own previous joints.

    sol (L, m, n) branches, valid (L, m), prev (L, n) -> (new (L, n), branch (L,), found (L,)).
    Pure element-wise numpy, so a sample gives the same bits in any batch.
    """
    cand = nearest_twin(sol, prev[:, None, :], lower, upper)  # (L, m, n)
    good = valid & in_range(cand, lower, upper)
    cost = np.where(good, np.sum(weights * np.abs(cand - prev[:, None, :]), axis=-1), np.inf)
    b = np.argmin(cost, axis=1)
    rows = np.arange(len(b))
    found = np.isfinite(cost[rows, b])
    new = np.where(found[:, None], cand[rows, b], prev)
    return new, np.where(found, b, -1), found


def _predict(solutions: np.ndarray, i: int, e: int, prev: np.ndarray, b: int,
             lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Guess the joints of samples i..e-1 if the track keeps branch b (-1: holds prev).

    Joint by joint, the 2 pi twin follows the branch continuously (as np.unwrap would), from
    prev = the twin used at sample i - 1. Only a guess: every sample is verified exactly.
    """
    L = e - i
    if b < 0 or i == 0:
        return np.broadcast_to(prev, (L, len(prev)))
    s = solutions[i - 1:e, b]  # (L + 1, n)
    k0 = np.rint((prev - s[0]) / (2.0 * np.pi))
    k = k0 - np.cumsum(np.rint(np.diff(s, axis=0) / (2.0 * np.pi)), axis=0)
    k = np.clip(k, -1, 1).astype(int) + 1
    return np.clip(s[1:] + _SHIFTS[k], lower, upper)


def _track_one(solutions: np.ndarray, valid: np.ndarray, q_start: np.ndarray,
               weights: np.ndarray, lower: np.ndarray, upper: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One track, speculatively batched: identical to applying the rule sample by sample.

    A batch of samples is evaluated with each sample's previous joints taken from a guess
    (the current branch continued, :func:`_predict`); the results are exact up to and
    including the first sample whose result differs from the guess (its own previous joints
    were right), so that many samples are accepted and the next batch starts after them.
    """
    N, m, n = solutions.shape
    q = np.empty((N, n))
    branch = np.full(N, -1)
    ok = np.zeros(N, dtype=bool)
    step = np.zeros(N)
    prev = np.asarray(q_start, dtype=float)
    b_last = -1
    i, W = 0, _SPEC_MIN
    while i < N:
        e = min(N, i + W)
        pred = _predict(solutions, i, e, prev, b_last, lower, upper)
        prevs = np.concatenate([prev[None, :], pred[:-1]], axis=0)
        new, b, found = _choose(solutions[i:e], valid[i:e], prevs, weights, lower, upper)
        miss = np.flatnonzero(np.any(new != pred, axis=1))
        k = int(miss[0]) + 1 if len(miss) else e - i  # samples i .. i + k - 1 are exact
        q[i:i + k] = new[:k]
        branch[i:i + k] = b[:k]
        ok[i:i + k] = found[:k]
        step[i:i + k] = np.max(np.abs(new[:k] - prevs[:k]), axis=-1)
        if i == 0:
            step[0] = 0.0
        prev, b_last = new[k - 1], int(b[k - 1])
        W = min(_SPEC_MAX, 2 * W) if k == e - i else max(_SPEC_MIN, 2 * k)
        i += k
    return q, branch, ok, step


#: above this many start configurations, :func:`track` tracks one start per class of 2 pi twins
#: and shifts it (:func:`track_twins`); up to it every start is tracked by the rule itself (an
#: arm with +-350 deg on two joints has up to 32 starts, with +-360 deg on five up to 256)
TWIN_TRACKING_ABOVE = 32


def twin_classes(starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Group start configurations (C, n) into classes of 2 pi twins (equal modulo 2 pi within
    1e-9 rad): per start its class representative (the class's first start, index into
    starts) and its shift from it (C, n), a multiple of 2 pi per joint."""
    two_pi = 2.0 * np.pi
    wrapped = np.mod(starts + np.pi, two_pi) - np.pi
    wrapped = np.where(wrapped > np.pi - 1e-9, wrapped - two_pi, wrapped)
    rep = np.empty(len(starts), dtype=int)
    reps: list[int] = []
    for c in range(len(starts)):
        for r in reps:
            if np.max(np.abs(wrapped[c] - wrapped[r])) <= 1e-9:
                rep[c] = r
                break
        else:
            reps.append(c)
            rep[c] = c
    shift = two_pi * np.rint((starts - starts[rep]) / two_pi)
    return rep, shift


def track_twins(solutions: np.ndarray, valid: np.ndarray, starts: np.ndarray,
                weights: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> TrackResult:
    """:func:`track` from many starts (C, n) that are mostly 2 pi twins of a few: each class
    of twins (:func:`twin_classes`) is tracked once, from its first start, by the rule with the
    joint ranges widened by 4 pi (so its path stays continuous, never wrapped at a limit), and
    every start of the class gets that path shifted by its own multiple of 2 pi per joint.
    Samples where the shifted path leaves the real joint range are not ok (that twin cannot
    follow the branch there without wrapping), and the path holds the last in-range joints
    from there on, as :func:`track` holds where no solution is found.

    Where a track stays in range and away from the meeting points of two branches this is the
    path :func:`track` gives from that start (the widened ranges change which twin of another
    branch is nearest only beyond the real limits); the cost is that of one track per class
    (at most 8 for a 6R arm) instead of one per start."""
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    rep, shift = twin_classes(starts)
    wide = 4.0 * np.pi
    reps = np.unique(rep)
    base = {int(r): _track_one(solutions, valid, starts[r], weights, lower - wide, upper + wide)
            for r in reps}
    index = {int(r): i for i, r in enumerate(reps)}
    which = np.array([index[int(r)] for r in rep])
    bq = np.stack([base[int(r)][0] for r in reps])[which]          # (C, N, n)
    bb = np.stack([base[int(r)][1] for r in reps])[which]
    bok = np.stack([base[int(r)][2] for r in reps])[which]
    bstep = np.stack([base[int(r)][3] for r in reps])[which]
    q = bq + shift[:, None, :]
    good = bok & np.all((q >= lower - LIMIT_TOL) & (q <= upper + LIMIT_TOL), axis=-1)
    after = np.cumsum(~good, axis=1) > 0                              # from the first bad on
    if after.any():
        first = np.argmax(after, axis=1)                              # (C,)
        rows = np.flatnonzero(after.any(axis=1))
        for c in rows:  # hold the last in-range joints (the start if none)
            f = int(first[c])
            q[c, f:] = q[c, f - 1] if f > 0 else starts[c]
        good &= ~after
        bb = np.where(after, -1, bb)
        bstep = np.where(after, 0.0, bstep)
    q = np.clip(q, lower, upper)
    return TrackResult(q=q, branch=bb, ok=good, max_step=bstep)


def track(solutions: np.ndarray, valid: np.ndarray, q_start: np.ndarray, weights: np.ndarray,
          lower: np.ndarray, upper: np.ndarray) -> TrackResult:
    """Pick per sample the solution nearest (weighted) to the previous sample's joints.

    ``solutions`` (N, m, n) and ``valid`` (N, m) are the closed-form branches of each sample;
    twins are taken per joint as the nearest in-range value, so a joint never wraps through
    +-180 deg when its range allows it to continue. Where no solution is valid the previous joints
    are held and ``ok`` is False. ``q_start`` (n,) gives one track; (C, n) gives C tracks at once
    (every TrackResult field then has a leading axis C).

    The rule is sequential (each sample depends on the one before), but it is evaluated in
    verified batches (see :func:`_track_one`), so the cost is a few numpy calls per branch
    change rather than per sample; the result is bit-for-bit the sample-by-sample one.
    Tracking from many starts (an arm with +-360 deg joints has up to 64 twins per branch)
    that takes longer than PROGRESS_S logs its progress (a warning: the command line shows it);
    above TWIN_TRACKING_ABOVE starts each class of 2 pi twins is tracked once
    (:func:`track_twins`).
    """
    q_start = np.asarray(q_start, dtype=float)
    single = q_start.ndim == 1
    starts = np.atleast_2d(q_start)                    # (C, n)
    solutions = np.asarray(solutions, dtype=float)
    valid = np.asarray(valid, dtype=bool)
    if len(starts) > TWIN_TRACKING_ABOVE and len(solutions):
        return track_twins(solutions, valid, starts, weights, lower, upper)
    N, m, n = solutions.shape
    C = starts.shape[0]
    q = np.empty((C, N, n))
    branch = np.full((C, N), -1)
    ok = np.zeros((C, N), dtype=bool)
    step = np.zeros((C, N))
    if N:
        t0 = last = time.perf_counter()
        for c in range(C):
            q[c], branch[c], ok[c], step[c] = _track_one(solutions, valid, starts[c], weights,
                                                         lower, upper)
            now = time.perf_counter()
            if now - last >= PROGRESS_S and c + 1 < C:
                last = now
                log.warning("tracking %d samples from %d start configurations: %d done, "
                            "%.0f s so far", N, C, c + 1, now - t0)
    if single:
        return TrackResult(q=q[0], branch=branch[0], ok=ok[0], max_step=step[0])
    return TrackResult(q=q, branch=branch, ok=ok, max_step=step)


def track_reference(solutions: np.ndarray, valid: np.ndarray, q_start: np.ndarray,
                    weights: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> TrackResult:
    """:func:`track` evaluated sample by sample (the definition; for tests and benchmarks)."""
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
