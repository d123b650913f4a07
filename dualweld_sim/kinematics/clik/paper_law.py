"""The closed-loop IK law of My et al. as published: eq. (13) integrated at a fixed step.

``qdot = J+ (xdot_d + Kp (x_d - x)) + (I - J+ J) qdot_0`` with the position-only Jacobian J
(3 x n) of the torch tip in the table frame W, ``J+ = J^T (J J^T)^-1``, ``Kp = 100`` on every
axis, explicit Euler at a fixed step (1 ms by default, as a Simulink fixed-step solver would)
and ``qdot_0 = 0`` by default.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Callable
from enum import Enum

import numpy as np

from .chain import RedundantChain
from .results import ClikResult, measure_pass
from .targets import TimedSeam

log = logging.getLogger(__name__)

#: q, t -> qdot (rad/s)
Rate = Callable[[np.ndarray, float], np.ndarray]


class Integrator(str, Enum):
    """How :func:`paper_law` integrates eq. (13) over one fixed step."""

    EULER = "euler"  # explicit Euler, as a Simulink fixed-step ode1 solver
    RK4 = "rk4"      # classic Runge-Kutta 4 (Simulink ode4), to show the law's own error


def eq13_rate(cell: RedundantChain, seam: TimedSeam, kp: float, qdot0: Rate | None) -> Rate:
    """The right-hand side of eq. (13): joint rates (n,) rad/s at joints q and seam time t."""
    eye = np.eye(cell.n)

    def f(qk: np.ndarray, tk: float) -> np.ndarray:
        s = cell.tool_in_work(qk)
        J = s.J[:3]
        e = seam.position(tk) - s.T[:3, 3]
        JJt = J @ J.T
        qd = J.T @ np.linalg.solve(JJt, seam.velocity(tk) + kp * e)
        if qdot0 is not None:
            qd = qd + (eye - J.T @ np.linalg.solve(JJt, J)) @ qdot0(qk, tk)
        return qd

    return f


def integrate_step(f: Rate, qk: np.ndarray, tk: float, dt: float, integrator: Integrator
                   ) -> np.ndarray:
    """q one fixed step dt (s) after qk at time tk."""
    if integrator is Integrator.EULER:
        return qk + dt * f(qk, tk)
    k1 = f(qk, tk)
    k2 = f(qk + 0.5 * dt * k1, tk + 0.5 * dt)
    k3 = f(qk + 0.5 * dt * k2, tk + 0.5 * dt)
    k4 = f(qk + dt * k3, tk + dt)
    return qk + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def paper_law(cell: RedundantChain, q0: np.ndarray, seam: TimedSeam, *, kp: float = 100.0,
              dt: float = 1e-3, integrator: Integrator = Integrator.EULER,
              qdot0: Rate | None = None) -> ClikResult:
    """Eq. (13) integrated at a fixed step along ``seam`` (e.g. ``seams.helix.Helix()``).

    ``q0`` (n,) rad must lie on the path at t = 0 (see ``start.solve_start``). ``qdot0(q, t)``
    -> (n,) rad/s is the null-space velocity (default 0: the paper does not state its choice).
    ``dt`` in s, ``kp`` in 1/s. The error is recorded at every step (N = duration / dt + 1
    samples). Started on the path, the continuous law keeps e = 0; what remains is the
    integrator's error: with Euler it is first order, about ``dt * r omega^2 / (2 kp)`` for the
    helix (r omega^2 its centripetal acceleration in W).
    """
    integrator = Integrator(integrator)
    t0 = time.perf_counter()
    n_steps = int(round(seam.duration / dt))
    t = np.arange(n_steps + 1) * dt
    q = np.empty((n_steps + 1, cell.n))
    q[0] = np.asarray(q0, dtype=float)
    f = eq13_rate(cell, seam, kp, qdot0)
    for k in range(n_steps):
        q[k + 1] = integrate_step(f, q[k], float(t[k]), dt, integrator)
    run_time = time.perf_counter() - t0
    res = measure_pass(f"paper_eq13_{integrator.value}", cell, seam, t, q,
                       np.zeros(len(t), dtype=int), np.zeros((len(t), 0)), dt, run_time, 0.0,
                       0.0, midpoint=False)
    log.info("paper law (%s): max path error %.3e m over %d steps of %g s (%.2f s)",
             integrator.value, res.max_path_error, n_steps, dt, run_time)
    return res
