"""The undamped Newton step of our law on Python floats (numpy's per-call cost dominates on
5x7 matrices): the same step as :func:`.newton.newton_step` wherever the 5-D task is undamped.

Undamped, the scaled pseudo-inverse is the plain one: ``J1+ = Js^T M^-1 S`` with
``Js = S J1``, ``M = Js Js^T`` (5x5, Cholesky); ``N1 v = v - Js^T M^-1 Js v``. The secondary
task's Jacobian J2 has nonzero columns only at the positioner joints, so
``J2 N1 = C R^T`` with ``R`` the columns ``N1 e_P`` and C (1 or 2 x n_p); its damped inverse
is ``J2t^T (J2t J2t^T + lambda^2 I)^-1`` with the smallest singular value in closed form
(1x1 or 2x2), the same damping law as :func:`.newton.dls`. The columns of J2t lie in the range
of N1, so ``N1 J2t^T = J2t^T`` is used in both projections (exact up to rounding).

Targets come as ``tl = (p, u1, u2, a_set, n)``, tuples of floats (:func:`target_floats`).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .chain import ChainPose, RedundantChain
from .options import OurLawOptions, damping2
from .targets import TaskTargets


def target_floats(tg: TaskTargets) -> tuple:
    """(p, u1, u2, a_set, n) of one sample's targets as tuples of Python floats."""
    u1, u2, a_set = np.asarray(tg.F, dtype=float).T.tolist()
    return (tuple(np.asarray(tg.p, dtype=float).tolist()), tuple(u1), tuple(u2), tuple(a_set),
            tuple(np.asarray(tg.n, dtype=float).tolist()))


def target_floats_of_samples(targets: TaskTargets) -> list[tuple]:
    """:func:`target_floats` of every sample of N samples' targets (converted at once)."""
    P = np.asarray(targets.p, dtype=float).tolist()
    U = np.swapaxes(np.asarray(targets.F, dtype=float), -1, -2).tolist()
    N = np.asarray(targets.n, dtype=float).tolist()
    return [(tuple(p), *map(tuple, u), tuple(n)) for p, u, n in zip(P, U, N)]


def pose_errors(pose: ChainPose, tl: tuple) -> tuple[float, float]:
    """|e_pos| (m) and the axis angle (rad) of a pose against the targets ``tl``."""
    (pt0, pt1, pt2), _, _, (s0, s1, s2), _ = tl
    p0, p1, p2 = pose.p_W
    a0, a1, a2 = pose.R_W[2]
    e0, e1, e2 = pt0 - p0, pt1 - p1, pt2 - p2
    c0, c1, c2 = a1 * s2 - a2 * s1, a2 * s0 - a0 * s2, a0 * s1 - a1 * s0
    return (math.sqrt(e0 * e0 + e1 * e1 + e2 * e2),
            math.atan2(math.sqrt(c0 * c0 + c1 * c1 + c2 * c2), a0 * s0 + a1 * s1 + a2 * s2))


def _chol5(m00, m10, m11, m20, m21, m22, m30, m31, m32, m33, m40, m41, m42, m43, m44):
    """Lower Cholesky factor (15 floats, row-major lower triangle) of a symmetric 5x5 matrix
    given by its lower triangle, or None when it is not positive definite."""
    if m00 <= 0.0:
        return None
    l00 = math.sqrt(m00)
    l10, l20, l30, l40 = m10 / l00, m20 / l00, m30 / l00, m40 / l00
    d = m11 - l10 * l10
    if d <= 0.0:
        return None
    l11 = math.sqrt(d)
    l21 = (m21 - l20 * l10) / l11
    l31 = (m31 - l30 * l10) / l11
    l41 = (m41 - l40 * l10) / l11
    d = m22 - l20 * l20 - l21 * l21
    if d <= 0.0:
        return None
    l22 = math.sqrt(d)
    l32 = (m32 - l30 * l20 - l31 * l21) / l22
    l42 = (m42 - l40 * l20 - l41 * l21) / l22
    d = m33 - l30 * l30 - l31 * l31 - l32 * l32
    if d <= 0.0:
        return None
    l33 = math.sqrt(d)
    l43 = (m43 - l40 * l30 - l41 * l31 - l42 * l32) / l33
    d = m44 - l40 * l40 - l41 * l41 - l42 * l42 - l43 * l43
    if d <= 0.0:
        return None
    return (l00, l10, l11, l20, l21, l22, l30, l31, l32, l33, l40, l41, l42, l43, math.sqrt(d))


def _chol5_solve(Lc: tuple, b0, b1, b2, b3, b4) -> tuple:
    """x = (L L^T)^-1 b for the factor of :func:`_chol5`."""
    l00, l10, l11, l20, l21, l22, l30, l31, l32, l33, l40, l41, l42, l43, l44 = Lc
    y0 = b0 / l00
    y1 = (b1 - l10 * y0) / l11
    y2 = (b2 - l20 * y0 - l21 * y1) / l22
    y3 = (b3 - l30 * y0 - l31 * y1 - l32 * y2) / l33
    y4 = (b4 - l40 * y0 - l41 * y1 - l42 * y2 - l43 * y3) / l44
    x4 = y4 / l44
    x3 = (y3 - l43 * x4) / l33
    x2 = (y2 - l32 * x3 - l42 * x4) / l22
    x1 = (y1 - l21 * x2 - l31 * x3 - l41 * x4) / l11
    x0 = (y0 - l10 * x1 - l20 * x2 - l30 * x3 - l40 * x4) / l00
    return x0, x1, x2, x3, x4


def _scaled_columns(pose: ChainPose, tl: tuple, L: float) -> list[tuple]:
    """The columns (5 floats per joint) of ``Js``: the 3 position rows, then the two axis rows
    ``(a x u_i) . omega`` scaled by L (m)."""
    _, (u10, u11, u12), (u20, u21, u22), _, _ = tl
    a0, a1, a2 = pose.R_W[2]
    c10, c11, c12 = (L * (a1 * u12 - a2 * u11), L * (a2 * u10 - a0 * u12),
                     L * (a0 * u11 - a1 * u10))
    c20, c21, c22 = (L * (a1 * u22 - a2 * u21), L * (a2 * u20 - a0 * u22),
                     L * (a0 * u21 - a1 * u20))
    return [(j0, j1, j2, c10 * w0 + c11 * w1 + c12 * w2, c20 * w0 + c21 * w1 + c22 * w2)
            for j0, j1, j2, w0, w1, w2 in pose.jac]


def _gram(cols: list[tuple]) -> tuple:
    """The lower triangle (15 floats, row-major) of ``M = Js Js^T``."""
    m00 = m10 = m11 = m20 = m21 = m22 = m30 = m31 = m32 = m33 = 0.0
    m40 = m41 = m42 = m43 = m44 = 0.0
    for j0, j1, j2, j3, j4 in cols:
        m00 += j0 * j0
        m10 += j1 * j0
        m11 += j1 * j1
        m20 += j2 * j0
        m21 += j2 * j1
        m22 += j2 * j2
        m30 += j3 * j0
        m31 += j3 * j1
        m32 += j3 * j2
        m33 += j3 * j3
        m40 += j4 * j0
        m41 += j4 * j1
        m42 += j4 * j2
        m43 += j4 * j3
        m44 += j4 * j4
    return (m00, m10, m11, m20, m21, m22, m30, m31, m32, m33, m40, m41, m42, m43, m44)


def _undamped_factor(m: tuple, opts: OurLawOptions) -> tuple | None:
    """Cholesky factor of M, or None when its smallest eigenvalue is below sigma_min^2 (the
    smallest singular value of Js below sigma_min: damped, the caller takes the SVD path)."""
    m00, m10, m11, m20, m21, m22, m30, m31, m32, m33, m40, m41, m42, m43, m44 = m
    s2 = opts.sigma_min ** 2
    if _chol5(m00 - s2, m10, m11 - s2, m20, m21, m22 - s2, m30, m31, m32, m33 - s2,
              m40, m41, m42, m43, m44 - s2) is None:
        return None
    return _chol5(*m)


class _Task5(NamedTuple):
    """The scaled 5-D task: Js's columns and the Cholesky factor of Js Js^T."""

    cols: list
    Lc: tuple

    def proj(self, v) -> list:
        """Js^T M^-1 v for 5 numbers v (v = Js x gives the range-space part of x)."""
        x0, x1, x2, x3, x4 = _chol5_solve(self.Lc, *v)
        return [x0 * j0 + x1 * j1 + x2 * j2 + x3 * j3 + x4 * j4
                for j0, j1, j2, j3, j4 in self.cols]

    def js(self, v) -> tuple:
        """Js v (5 numbers) for n joint values v."""
        s0 = s1 = s2_ = s3 = s4 = 0.0
        for (j0, j1, j2, j3, j4), vj in zip(self.cols, v):
            s0 += j0 * vj
            s1 += j1 * vj
            s2_ += j2 * vj
            s3 += j3 * vj
            s4 += j4 * vj
        return s0, s1, s2_, s3, s4

    def null_columns(self, first: int) -> list[list]:
        """The columns ``N1 e_i`` of N1 for the joints i >= first (the positioner's)."""
        R = []
        for i in range(first, len(self.cols)):
            r = self.proj(self.cols[i])
            r = [-v for v in r]
            r[i] += 1.0
            R.append(r)
        return R


def _primary_step(task: _Task5, pose: ChainPose, tl: tuple, L: float) -> list:
    """dq1 = J1+ e1 with the scaled error e1 = (e_p, -L u1.a, -L u2.a)."""
    (pt0, pt1, pt2), (u10, u11, u12), (u20, u21, u22), _, _ = tl
    a0, a1, a2 = pose.R_W[2]
    p0, p1, p2 = pose.p_W
    return task.proj((pt0 - p0, pt1 - p1, pt2 - p2, -L * (u10 * a0 + u11 * a1 + u12 * a2),
                      -L * (u20 * a0 + u21 * a1 + u22 * a2)))


def _normal_in_base(pose: ChainPose, tl: tuple) -> tuple[float, float, float]:
    """The seam normal of the targets expressed in world B."""
    nw0, nw1, nw2 = tl[4]
    xw, yw, zw, _ = pose.W_B
    return (xw[0] * nw0 + yw[0] * nw1 + zw[0] * nw2, xw[1] * nw0 + yw[1] * nw1 + zw[1] * nw2,
            xw[2] * nw0 + yw[2] * nw1 + zw[2] * nw2)


def _downhand_one_axis(task: _Task5, pose: ChainPose, nb: tuple, dq1: list, nr: int,
                       opts: OurLawOptions, null_step: list | None) -> list:
    """dq with the downhand angle about the single positioner axis and the null motion."""
    nb0, nb1, nb2 = nb
    ax0, ax1, _ = pose.pos_axes_B[0]
    # signed angle about the axis from n_b to +z: atan2(ax . (n_b x z), n_b . z)
    e2 = math.atan2(ax0 * nb1 - ax1 * nb0, nb2)
    r = task.null_columns(nr)[0]
    rr = sum(v * v for v in r)
    den = rr + damping2(math.sqrt(rr), opts)
    c = (opts.downhand_gain * e2 - dq1[nr]) / den
    dq = [d1 + c * rv for d1, rv in zip(dq1, r)]
    if null_step is not None:
        nv = task.proj(task.js(null_step))
        cr = sum(rv * w for rv, w in zip(r, null_step)) / den
        dq = [d + w - pv - cr * rv for d, w, pv, rv in zip(dq, null_step, nv, r)]
    return dq


def _damped_inverse_2x2(t0: list, t1: list, opts: OurLawOptions) -> tuple[float, float, float]:
    """(G + lambda^2 I)^-1 (i00, i01, i11) of G = J2t J2t^T for the rows t0, t1 of J2t, with
    lambda from G's smallest eigenvalue (closed form)."""
    g00 = sum(v * v for v in t0)
    g01 = sum(v * w for v, w in zip(t0, t1))
    g11 = sum(v * v for v in t1)
    half = 0.5 * (g00 + g11)
    lmin = half - math.sqrt((0.5 * (g00 - g11)) ** 2 + g01 * g01)
    lam2 = damping2(math.sqrt(max(lmin, 0.0)), opts)
    h00, h11 = g00 + lam2, g11 + lam2
    det = h00 * h11 - g01 * g01
    return h11 / det, -g01 / det, h00 / det


def _downhand_two_axes(task: _Task5, pose: ChainPose, nb: tuple, dq1: list, nr: int,
                       opts: OurLawOptions, null_step: list | None) -> list:
    """dq with the normal's horizontal components in world zeroed by the two positioner axes
    (J2 = [0 | C], C[k][i] = (a_i x n_b)_k, k = x, y; e2 = -n_b[:2]) and the null motion."""
    nb0, nb1, nb2 = nb
    n, m = len(task.cols), len(task.cols) - nr
    R = task.null_columns(nr)
    C = [[ay * nb2 - az * nb1 for ax_, ay, az in pose.pos_axes_B],
         [az * nb0 - ax_ * nb2 for ax_, ay, az in pose.pos_axes_B]]
    t0 = [sum(C[0][i] * R[i][j] for i in range(m)) for j in range(n)]
    t1 = [sum(C[1][i] * R[i][j] for i in range(m)) for j in range(n)]
    i00, i01, i11 = _damped_inverse_2x2(t0, t1, opts)

    def j2tp(b0, b1):  # J2t^T (G + lambda^2 I)^-1 b
        k0, k1 = i00 * b0 + i01 * b1, i01 * b0 + i11 * b1
        return [k0 * v + k1 * w for v, w in zip(t0, t1)]

    qp = dq1[nr:]
    g = opts.downhand_gain
    b0 = -g * nb0 - sum(C[0][i] * qp[i] for i in range(m))
    b1 = -g * nb1 - sum(C[1][i] * qp[i] for i in range(m))
    dq = [d1 + d2 for d1, d2 in zip(dq1, j2tp(b0, b1))]
    if null_step is not None:
        nv = task.proj(task.js(null_step))
        sv = j2tp(sum(v * w for v, w in zip(t0, null_step)),
                  sum(v * w for v, w in zip(t1, null_step)))
        dq = [d + w - pv - s for d, w, pv, s in zip(dq, null_step, nv, sv)]
    return dq


def fast_step(cell: RedundantChain, pose: ChainPose, tl: tuple, opts: OurLawOptions,
              null_step: list | None) -> list | None:
    """:func:`.newton.newton_step`'s step dq (list of n floats) from a pose with its Jacobian;
    ``null_step`` (n floats, rad) is the joint-limit displacement to project
    (``null_velocity * dt`` there). None when the row-scaled 5-D Jacobian's smallest singular
    value is below ``sigma_min`` (its damping is then nonzero: the caller takes the SVD path).
    """
    L = opts.axis_length
    cols = _scaled_columns(pose, tl, L)
    Lc = _undamped_factor(_gram(cols), opts)
    if Lc is None:
        return None
    task = _Task5(cols=cols, Lc=Lc)
    dq1 = _primary_step(task, pose, tl, L)
    nb = _normal_in_base(pose, tl)
    nr = cell.n_robot
    if len(cols) - nr == 1:
        return _downhand_one_axis(task, pose, nb, dq1, nr, opts, null_step)
    return _downhand_two_axes(task, pose, nb, dq1, nr, opts, null_step)
