"""Newton iterations of our law at one path sample, from the previous samples' solution."""
from __future__ import annotations

import math

import numpy as np

from ...errors import IKFailed
from .chain import RedundantChain
from .fast_step import fast_step, pose_errors, target_floats
from .newton import newton_step
from .options import OurLawOptions
from .targets import TaskTargets
from .tasks import limits_gradient


class ClikNotConverged(IKFailed):
    """A path sample whose Newton correction did not reach the tolerance.

    Carries (besides ``target``, ``best_q``, ``residual`` of :class:`IKFailed`) the sample time
    ``t`` (s), its index ``sample``, and ``history``: the residual norm after every iteration.
    """

    def __init__(self, message: str, *, t: float, sample: int, target: np.ndarray,
                 best_q: np.ndarray, residual: float, history: np.ndarray):
        super().__init__(message, target=target, best_q=best_q, residual=residual)
        self.t = t
        self.sample = sample
        self.history = history


def _null_displacement(qs: list, null_velocity: np.ndarray | None, dt: float,
                       q_prev: np.ndarray | None) -> list | None:
    """The first iteration's null-space displacement (n floats, rad): ``null_velocity * dt``,
    less the prediction's move ``q - q_prev`` when q was predicted from q_prev."""
    if null_velocity is None:
        return None
    null = (np.asarray(null_velocity, dtype=float) * dt).tolist()
    if q_prev is not None:
        null = [w - (a - b) for w, a, b in zip(null, qs, np.asarray(q_prev).tolist())]
    return null


def _step(cell: RedundantChain, qs: list, pose, tg: TaskTargets, tl: tuple,
          opts: OurLawOptions, null: list | None) -> list:
    """One Newton step from qs: the float path, or the SVD reference where the task is damped."""
    if pose.jac is None:
        pose = cell.pose_one(qs)
    step = fast_step(cell, pose, tl, opts, null)
    if step is None:  # damped: the SVD path
        nv = None if null is None else np.array(null)
        step = newton_step(cell, np.array(qs), tg, opts, nv, 1.0).dq.tolist()
    return [a + b for a, b in zip(qs, step)]


def converge(cell: RedundantChain, q: np.ndarray, tg: TaskTargets, opts: OurLawOptions,
             null_velocity: np.ndarray | None, dt: float, t: float, sample: int,
             q_prev: np.ndarray | None = None, tl: tuple | None = None
             ) -> tuple[np.ndarray, int, np.ndarray]:
    """Newton iterations at one sample (targets tg of one sample) until both errors are below
    tolerance.

    ``q`` is the initial guess. With ``q_prev`` (the previous sample's converged q, when q is
    a prediction from it), the first iteration's null-space displacement is
    ``null_velocity * dt - (q - q_prev)`` instead of ``null_velocity * dt``: the motion in the
    null space of both tasks, counted from q_prev, is then the joint-limit velocity for one
    sample interval whatever the prediction carried (to first order), and that first step is
    taken even when the guess is already within tolerance. ``tl``: the targets as
    :func:`.fast_step.target_floats` (computed from tg when not given).

    Returns (q, iterations, residual history (iterations + 1,)); the residual is
    sqrt(|e_pos|^2 + angle^2) (m, rad). Raises ClikNotConverged with the evidence.
    """
    if tl is None:
        tl = target_floats(tg)
    qs = q.tolist() if isinstance(q, np.ndarray) else list(q)
    null = _null_displacement(qs, null_velocity, dt, q_prev)
    hist = []
    for it in range(opts.max_iter + 1):
        # the first iteration will (almost always) step: its Jacobian comes with the pose
        pose = cell.pose_one(qs, jacobian=it == 0)
        e_pos, e_axis = pose_errors(pose, tl)
        hist.append(math.hypot(e_pos, e_axis))
        if (e_pos < opts.tol_pos and e_axis < opts.tol_axis
                and (it > 0 or q_prev is None or opts.max_iter == 0)):
            return np.array(qs), it, np.asarray(hist)
        if it == opts.max_iter:
            break
        qs = _step(cell, qs, pose, tg, tl, opts, null if it == 0 else None)
    raise _not_converged(np.array(qs), tg, opts, np.asarray(hist), e_pos, e_axis, t, sample)


def _not_converged(q: np.ndarray, tg: TaskTargets, opts: OurLawOptions, history: np.ndarray,
                   e_pos: float, e_axis: float, t: float, sample: int) -> ClikNotConverged:
    return ClikNotConverged(
        f"sample {sample} (t = {t:.4f} s) did not converge in {opts.max_iter} Newton iterations:"
        f" |e_pos| = {e_pos:.3e} m, axis error = {e_axis:.3e} rad (tolerances "
        f"{opts.tol_pos:g} m, {opts.tol_axis:g} rad); residual per iteration "
        f"{np.array2string(history, precision=2)}; q = {np.array2string(q, precision=4)} rad",
        t=t, sample=sample, target=tg.p, best_q=q, residual=float(history[-1]), history=history)


def _predict(q: np.ndarray, k: int, order: int) -> np.ndarray | None:
    """Initial guess for sample k from the converged samples q[:k] (k >= 1): polynomial
    extrapolation of the given order (1: linear; 2: quadratic); None (no prediction: start
    from q[k-1]) for order 0 and while fewer than order + 1 samples are solved (a lower-order
    guess would leave a larger error after the one step)."""
    if order <= 0 or k <= order:
        return None
    if order == 1:
        return 2.0 * q[k - 1] - q[k - 2]
    return 3.0 * (q[k - 1] - q[k - 2]) + q[k - 3]


def _moved(tl: tuple, tl_prev: tuple, opts: OurLawOptions) -> bool:
    """True when the targets moved so far from the previous sample's that a q converged there
    cannot be within tolerance here (|dp| >= 2 tol_pos or the set axis' chord >= 2 tol_axis)."""
    (p0, p1, p2), _, _, (a0, a1, a2), _ = tl
    (r0, r1, r2), _, _, (b0, b1, b2), _ = tl_prev
    return ((p0 - r0) ** 2 + (p1 - r1) ** 2 + (p2 - r2) ** 2 >= 4.0 * opts.tol_pos ** 2
            or (a0 - b0) ** 2 + (a1 - b1) ** 2 + (a2 - b2) ** 2 >= 4.0 * opts.tol_axis ** 2)


def converge_predicted(cell: RedundantChain, q: np.ndarray, k: int, tg: TaskTargets,
                       opts: OurLawOptions, dt: float, t: float, tl: tuple, tl_prev: tuple
                       ) -> tuple[np.ndarray, int, np.ndarray]:
    """Sample k of a pass (k >= 1) from the converged samples q[:k] (targets ``tl``, the
    previous sample's ``tl_prev``, as :func:`.fast_step.target_floats`).

    Where q[k-1] could already be converged here (the targets hardly moved: a dwell), the
    sample starts from q[k-1] exactly as without prediction, with the joint-limit velocity at
    q[k-1] (no step if it is converged). Otherwise Newton starts from the extrapolated guess
    (``opts.extrapolation``) and takes at least the one step that carries the joint-limit
    motion, the velocity taken at the midpoint of q[k-1] and the guess (a second-order rule
    for the null-space motion: the velocity at either end alone errs by the same amount with
    opposite signs); should it not converge, the sample is redone from q[k-1].
    """
    lower, upper = cell.lower, cell.upper
    qp = q[k - 1]
    order = opts.extrapolation if _moved(tl, tl_prev, opts) else 0
    guess = _predict(q, k, order)
    if guess is not None:
        v = -opts.k_limits * limits_gradient(0.5 * (qp + guess), lower, upper)
        try:
            return converge(cell, guess, tg, opts, v, dt, t, k, q_prev=qp, tl=tl)
        except ClikNotConverged:
            pass
    v = -opts.k_limits * limits_gradient(qp, lower, upper)
    return converge(cell, qp, tg, opts, v, dt, t, k, tl=tl)
