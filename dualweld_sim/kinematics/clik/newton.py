"""One task-priority Newton step of our law: the numpy reference with SVD-based damping.

Priority 1: the 5-D task (tip position; torch axis through its two components along u1, u2,
which vanish when the axis is on target). Priority 2: downhand (:func:`tasks.downhand_task`).
Priority 3: joint-limit avoidance at a given velocity, in what is left. The iterations take the
same step from :mod:`.fast_step` (Python floats, Cholesky) and come here only where the 5-D task
is damped (its smallest singular value below ``sigma_min``).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .chain import RedundantChain, ToolJacobian
from .options import OurLawOptions, damping2
from .targets import TaskTargets
from .tasks import cross3, downhand_task


class NewtonStep(NamedTuple):
    """The step dq (n,) rad and the errors before it: |e_pos| (m), axis angle (rad)."""

    dq: np.ndarray
    e_pos: float
    e_axis: float


def dls(J: np.ndarray, opts: OurLawOptions) -> np.ndarray:
    """Damped pseudo-inverse (n, m) with damping from the smallest singular value."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    lam2 = damping2(s[-1], opts)
    return (Vt.T * (s / (s ** 2 + lam2))) @ U.T


def _errors(s: ToolJacobian, tg: TaskTargets) -> tuple[np.ndarray, float, float]:
    """Tip position error e_p (3,) m, its norm, and the axis angle (rad) to the set axis."""
    a = s.T[:3, 2]
    e_p = tg.p - s.T[:3, 3]
    ca = cross3(a.tolist(), tg.F[:, 2].tolist())
    ang = float(np.arctan2(np.sqrt(ca[0] * ca[0] + ca[1] * ca[1] + ca[2] * ca[2]),
                           a @ tg.F[:, 2]))
    return e_p, float(np.sqrt(e_p @ e_p)), ang


def _primary(s: ToolJacobian, tg: TaskTargets, e_p: np.ndarray, opts: OurLawOptions
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 5-D task's Jacobian J1 (5, n), its damped pseudo-inverse J1p (n, 5) in the metric
    with the axis rows scaled to metres by ``axis_length``, and its step dq1 = J1p e1."""
    a = s.T[:3, 2]
    a_l, F_l = a.tolist(), tg.F.T.tolist()  # F_l: the columns u1, u2, a_set
    e_a = -np.array([tg.F[:, 0] @ a, tg.F[:, 1] @ a])
    J1 = np.empty((5, s.J.shape[-1]))
    J1[:3] = s.J[:3]
    J1[3:] = np.array([cross3(a_l, F_l[0]), cross3(a_l, F_l[1])]) @ s.J[3:]
    L = opts.axis_length
    scale = np.array([1.0, 1.0, 1.0, L, L])
    J1p = dls(scale[:, None] * J1, opts) * scale[None, :]
    return J1, J1p, J1p @ np.concatenate([e_p, e_a])


def newton_step(cell: RedundantChain, q: np.ndarray, tg: TaskTargets, opts: OurLawOptions,
                null_velocity: np.ndarray | None, dt: float) -> NewtonStep:
    """One step toward the targets of one sample; with ``null_velocity`` (rad/s, first
    iteration of a sample) the joint-limit motion for ``dt`` seconds is added in the null space
    of both tasks."""
    s = cell.tool_in_work(q)
    e_p, e_pos, ang = _errors(s, tg)
    J1, J1p, dq1 = _primary(s, tg, e_p, opts)
    eye = np.eye(cell.n)
    N1 = eye - J1p @ J1
    e2, J2 = downhand_task(cell, q, tg.n)
    J2t = J2 @ N1
    J2tp = dls(J2t, opts)
    dq2 = J2tp @ (opts.downhand_gain * e2 - J2 @ dq1)
    dq = dq1 + N1 @ dq2
    if null_velocity is not None:
        N2 = N1 @ (eye - J2tp @ J2t)
        dq = dq + N2 @ (null_velocity * dt)
    return NewtonStep(dq=dq, e_pos=e_pos, e_axis=ang)
