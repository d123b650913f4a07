"""Path following with our converged law: any sequence of targets (welds, approach, retract)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .chain import RedundantChain
from .converge import ClikNotConverged, converge, converge_predicted
from .fast_step import target_floats_of_samples
from .options import OurLawOptions
from .targets import TaskTargets


@dataclass(frozen=True)
class FollowResult:
    """Converged joints q (N, n) rad, Newton iterations (N,), or the sample that failed (then
    q and iterations hold the samples before it). ``residuals`` (N, max_iter + 1): residual
    norm (m, rad) before each iteration and after the last, NaN-padded."""

    q: np.ndarray
    iterations: np.ndarray
    failure: ClikNotConverged | None = None
    residuals: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))


def follow(cell: RedundantChain, targets: TaskTargets, q0: np.ndarray, dt: float,
           t0: float = 0.0, opts: OurLawOptions = OurLawOptions()) -> FollowResult:
    """Our law over given targets of N samples, sampled every ``dt`` s (sample k at time
    t0 + k dt).

    Each sample is converged from the extrapolation of the previous ones (see
    ``converge.converge_predicted``), joint-limit avoidance at ``k_limits`` runs in the null
    space of both tasks, a dwell (targets repeated) stands still. Stops at the first sample
    that does not converge and returns the samples solved so far with the failure.
    """
    n = len(targets.p)
    q = np.empty((n, cell.n))
    iters = np.zeros(n, dtype=int)
    resid = np.full((n, opts.max_iter + 1), np.nan)
    qk = np.asarray(q0, dtype=float)
    tls = target_floats_of_samples(targets)
    for k in range(n):
        tg = TaskTargets(p=targets.p[k], F=targets.F[k], n=targets.n[k])
        try:
            if k == 0:
                qk, it, hist = converge(cell, qk, tg, opts, None, dt, t0, 0, tl=tls[0])
            else:
                qk, it, hist = converge_predicted(cell, q, k, tg, opts, dt, t0 + k * dt,
                                                  tls[k], tls[k - 1])
        except ClikNotConverged as exc:
            return FollowResult(q=q[:k], iterations=iters[:k], failure=exc,
                                residuals=resid[:k])
        q[k], iters[k] = qk, it
        resid[k, :len(hist)] = hist
    return FollowResult(q=q, iterations=iters, residuals=resid)
