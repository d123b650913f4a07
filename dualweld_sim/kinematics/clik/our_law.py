"""Our law over a whole timed seam (e.g. the helix of eq. (14)).

A 5-D task (torch tip position + torch axis direction, roll about the axis free) solved to
convergence at every path sample by damped (adaptive) Newton iterations, with two null-space
objectives: downhand (the seam normal in world points up, which the positioner angle achieves)
as a secondary task, and joint-limit avoidance in what is left. Because every sample is
converged to 1e-9 m / 1e-9 rad, the path error does not depend on the sampling step, and there
is no Kp: a CLIK gain only shapes how an error decays, and ours does not survive the sample.
"""
from __future__ import annotations

import logging
import time

import numpy as np

from .chain import RedundantChain
from .follow import follow
from .options import OurLawOptions
from .results import ClikResult, measure_pass
from .start import solve_start
from .targets import TimedSeam, helix_targets

log = logging.getLogger(__name__)


def our_law(cell: RedundantChain, seam: TimedSeam, *, dt: float = 0.01,
            q0: np.ndarray | None = None, work_angle: float = 0.0, travel_angle: float = 0.0,
            opts: OurLawOptions = OurLawOptions()) -> ClikResult:
    """Solve the pass along ``seam`` (e.g. ``seams.helix.Helix()``, eq. (14)) sample by
    sample, every ``dt`` s over ``seam.duration``.

    Each sample's initial guess is the quadratic extrapolation of the last three converged
    samples (``opts.extrapolation``; the previous sample while fewer are solved, and in a
    dwell); the first Newton iteration carries the joint-limit avoidance step (``k_limits`` x
    gradient for ``dt`` s, projected through both tasks' null spaces and counted from the
    previous sample, so the null-space motion is a smooth velocity, not a jump; see
    ``converge.converge_predicted``), then the iterations run to |e_pos| < tol_pos and axis
    error < tol_axis. With the extrapolated guess one Newton step (and the check after it)
    converges a sample of the helix. ``work_angle``/``travel_angle`` (rad) set the torch axis
    against the seam frame (see ``targets.torch_frame``). ``q0`` (n,) defaults to
    ``start.solve_start``. Raises ``ClikNotConverged`` at the first sample that fails.
    """
    t_start = time.perf_counter()
    if q0 is None:
        q0 = solve_start(cell, seam, work_angle=work_angle, travel_angle=travel_angle,
                         opts=opts)
    n = int(round(seam.duration / dt))
    t = np.arange(n + 1) * dt
    solved = follow(cell, helix_targets(seam, t, work_angle, travel_angle), q0, dt, opts=opts)
    if solved.failure is not None:
        raise solved.failure
    run_time = time.perf_counter() - t_start
    res = measure_pass("ours_5d_dls_newton", cell, seam, t, solved.q, solved.iterations,
                       solved.residuals, dt, run_time, work_angle, travel_angle, midpoint=True)
    log.info("our law: max path error %.3e m, axis %.2e deg, downhand %.3f deg, %d samples "
             "(%.2f s)", res.max_path_error, np.rad2deg(res.max_axis_error),
             np.rad2deg(res.max_downhand_deviation), n + 1, run_time)
    return res
