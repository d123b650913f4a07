"""Start solving: a joint vector on the path at its first sample, away from the joint limits."""
from __future__ import annotations

import numpy as np

from ...errors import IKFailed
from .chain import RedundantChain
from .converge import ClikNotConverged, converge
from .options import OurLawOptions
from .targets import TaskTargets, TimedSeam, helix_targets
from .tasks import limits_gradient

#: robot seed postures for the start search (rad): torch down over a point in front
START_SEEDS = (
    np.array([0.0, 0.3, 0.3, 0.0, 1.2, 0.0, 0.0]),
    np.array([0.0, 0.3, 0.3, 0.0, 1.2, np.pi / 2, 0.0]),
    np.array([0.0, 0.3, 0.3, 0.0, 1.2, -np.pi / 2, 0.0]),
    np.array([0.0, 0.3, 0.3, 0.0, 1.2, np.pi, 0.0]),
)


def solve_start(cell: RedundantChain, seam: TimedSeam, *, work_angle: float = 0.0,
                travel_angle: float = 0.0, opts: OurLawOptions = OurLawOptions(),
                seeds: tuple[np.ndarray, ...] = START_SEEDS, relax_iter: int = 200
                ) -> np.ndarray:
    """A joint vector (n,) on ``seam`` (e.g. the helix) at t = 0: tip on the seam, torch axis
    at its set direction, seam downhand, and the free roll relaxed toward the middle of the
    joint ranges.

    Each seed is first converged (Newton with the downhand secondary task), then relaxed along
    the remaining null space by ``relax_iter`` joint-limit gradient steps, each followed by a
    Newton correction. The in-range result with the lowest limit cost wins. Raises IKFailed
    when no seed gives one.
    """
    return solve_start_at(cell, helix_targets(seam, 0.0, work_angle, travel_angle), opts=opts,
                          seeds=seeds, relax_iter=relax_iter)


def _full_seed(cell: RedundantChain, seed: np.ndarray) -> np.ndarray:
    """A seed of robot joints (or of all n) completed with zeros for the positioner joints."""
    seed = np.asarray(seed, float)
    if len(seed) != cell.n:
        seed = np.concatenate([seed[:cell.n_robot], np.zeros(cell.n - cell.n_robot)])
    return seed


def _relaxed(cell: RedundantChain, seed: np.ndarray, tg: TaskTargets, opts: OurLawOptions,
             relax_iter: int) -> np.ndarray:
    """The seed converged onto the targets, then moved ``relax_iter`` times along the null
    space down the joint-limit gradient (and converged again). Raises ClikNotConverged."""
    q, _, _ = converge(cell, seed, tg, opts, None, 0.0, 0.0, 0)
    for _ in range(relax_iter):
        v = -opts.k_limits * limits_gradient(q, cell.lower, cell.upper) * 20.0
        q, _, _ = converge(cell, q, tg, opts, v, 0.05, 0.0, 0)
    return q


def _limit_cost(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Sum of the squared joint offsets from mid-range, in half ranges."""
    mid, half = 0.5 * (lower + upper), 0.5 * (upper - lower)
    return float(np.sum(((q - mid) / half) ** 2))


def solve_start_at(cell: RedundantChain, tg: TaskTargets, *,
                   opts: OurLawOptions = OurLawOptions(),
                   seeds: tuple[np.ndarray, ...] = START_SEEDS, relax_iter: int = 200
                   ) -> np.ndarray:
    """:func:`solve_start` for the targets of one sample (p, F, n in W). Robot seeds (n_robot
    or n values) are completed with zeros for the positioner joints."""
    best, best_cost, last_err = None, np.inf, None
    for seed in seeds:
        try:
            q = _relaxed(cell, _full_seed(cell, seed), tg, opts, relax_iter)
        except ClikNotConverged as exc:
            last_err = exc
            continue
        if not cell.in_range(q):
            continue
        cost = _limit_cost(q, cell.lower, cell.upper)
        if cost < best_cost:
            best, best_cost = q, cost
    if best is None:
        raise IKFailed("no start configuration on the path at t = 0 from any seed"
                       + (f"; last failure: {last_err}" if last_err else ""),
                       target=tg.p, best_q=None if last_err is None else last_err.best_q,
                       residual=None if last_err is None else last_err.residual)
    return best
