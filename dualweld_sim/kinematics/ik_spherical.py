"""Closed-form inverse kinematics of 6R arms with the ortho-parallel, spherical-wrist layout.

The layout is the one of Table 1 of Zhang & Ouyang (2012) and of Craig's PUMA 560 (modified DH):

    alpha_{i-1} = 0, -90, 0, -90, +90, -90 deg;  a_0 = a_4 = a_5 = 0;  d_5 = 0

with free a_1 (shoulder offset), a_2, a_3, d_1, d_2 + d_3 (lateral offset), d_4 and d_6 (flange
offset along the last axis). Up to 8 solutions: shoulder (2) x elbow (2) x wrist flip (2).
All arrays are batched over leading axes; lengths in metres, angles in radians.
"""
from __future__ import annotations

import numpy as np

from ..transforms import wrap_angle as _wrap
from .dh import DHChain, DHConvention

_EXPECTED_ALPHA = np.deg2rad([0.0, -90.0, 0.0, -90.0, 90.0, -90.0])
#: below this |sin(theta5)| the wrist is treated as singular (theta4 + theta6 only is defined)
WRIST_SINGULAR_EPS = 1e-12
#: below this |sin(theta5)| theta6 is computed from theta4 (exact) rather than on its own
WRIST_NEAR_SINGULAR = 1e-6


def check_layout(chain: DHChain) -> None:
    """Raise ValueError unless ``chain`` has the layout this solver handles."""
    if chain.convention is not DHConvention.MODIFIED or chain.n != 6:
        raise ValueError("closed-form IK needs a 6-joint chain in modified DH")
    alpha = np.array([r.alpha for r in chain.rows])
    bad = []
    if not np.allclose(alpha, _EXPECTED_ALPHA, atol=1e-12):
        bad.append(f"alpha={np.rad2deg(alpha).round(6).tolist()} deg")
    r = chain.rows
    if abs(r[0].a) > 1e-12 or abs(r[4].a) > 1e-12 or abs(r[5].a) > 1e-12 or abs(r[4].d) > 1e-12:
        bad.append("a_0, a_4, a_5 and d_5 must be 0 (spherical wrist)")
    if r[2].a <= 0:
        bad.append("a_2 must be > 0")
    if bad:
        raise ValueError("chain is not ortho-parallel with a spherical wrist: " + "; ".join(bad))



def ik_all(chain: DHChain, T: np.ndarray, theta4_ref: np.ndarray | float = 0.0
           ) -> tuple[np.ndarray, np.ndarray]:
    """All closed-form solutions for flange poses ``T`` (..., 4, 4) in the chain's base frame.

    Returns ``q`` (..., 8, 6) in (-pi, pi] and ``reachable`` (..., 8): False where that branch
    does not reach the pose (no joint-range check here). At a wrist singularity theta4 is set to
    ``theta4_ref`` (joint value, rad) and theta6 takes the rest of the rotation. Joint signs
    and offsets of the rows are applied: q_i = sign_i (theta_i - offset_i).
    """
    T = np.asarray(T, dtype=float)
    Tdh = chain.dh_pose(T)
    rows = chain.rows
    a1, a2, a3 = rows[1].a, rows[2].a, rows[3].a
    d1, D, d4, d6 = rows[0].d, rows[1].d + rows[2].d, rows[3].d, rows[5].d
    off = chain.offsets
    sg = chain.signs
    lead = T.shape[:-2]

    # rotation columns and the wrist centre as separate (...,) arrays (no small-matrix products)
    r00, r01, r02 = Tdh[..., 0, 0], Tdh[..., 0, 1], Tdh[..., 0, 2]
    r10, r11, r12 = Tdh[..., 1, 0], Tdh[..., 1, 1], Tdh[..., 1, 2]
    r20, r21, r22 = Tdh[..., 2, 0], Tdh[..., 2, 1], Tdh[..., 2, 2]
    px = Tdh[..., 0, 3] - d6 * r02
    py = Tdh[..., 1, 3] - d6 * r12
    pz = Tdh[..., 2, 3] - d6 * r22

    # shoulder: Rz(-theta1) (px, py) = (X1, D)
    rho2 = px * px + py * py
    disc1 = rho2 - D * D
    ok1 = disc1 >= -1e-18
    s = np.sqrt(np.maximum(disc1, 0.0))
    X1 = np.stack([s, -s], axis=-1)  # (..., 2)
    th1 = np.arctan2(py, px)[..., None] - np.arctan2(D, X1)

    # elbow: planar two-link in the arm plane
    X = X1 - a1
    Y = -(pz - d1)[..., None]
    L = np.hypot(a3, d4)
    phi = np.arctan2(d4, a3)
    K = (X * X + Y * Y - a2 * a2 - a3 * a3 - d4 * d4) / (2.0 * a2 * L)
    ok2 = np.abs(K) <= 1.0 + 1e-12
    acK = np.arccos(np.clip(K, -1.0, 1.0))
    th3 = np.stack([-phi + acK, -phi - acK], axis=-1)  # (..., 2 shoulder, 2 elbow)
    c3, s3 = np.cos(th3), np.sin(th3)
    wx = a2 + a3 * c3 - d4 * s3
    wy = a3 * s3 + d4 * c3
    th2 = np.arctan2(Y, X)[..., None] - np.arctan2(wy, wx)

    # R_0_3 = Rz(th1) Rx(-90) Rz(th2 + th3); M = Rx(+90) R_0_3^T R = Rz(th4) Ry(-th5) Rz(th6).
    # Rows of R_0_3^T R: row0 = c23 u - s23 R[2], row1 = -s23 u - c23 R[2], row2 = v with
    # u = c1 R[0] + s1 R[1], v = -s1 R[0] + c1 R[1] (R[k] the k-th row of R); M's rows are
    # (row0, -row2, row1). Only the entries the angles need are formed.
    c1, s1 = np.cos(th1), np.sin(th1)  # (..., 2)
    c1e, s1e = c1[..., None], s1[..., None]
    t23 = th2 + th3
    c23, s23 = np.cos(t23), np.sin(t23)  # (..., 2, 2)

    def u_(j0, j1):
        return (c1e * j0[..., None, None] + s1e * j1[..., None, None],
                c1e * j1[..., None, None] - s1e * j0[..., None, None])

    u0, v0 = u_(r00, r10)
    u1, v1 = u_(r01, r11)
    u2, v2 = u_(r02, r12)
    R20, R21, R22 = r20[..., None, None], r21[..., None, None], r22[..., None, None]
    M02 = c23 * u2 - s23 * R22
    M12 = -v2
    M22 = -s23 * u2 - c23 * R22
    M21 = -s23 * u1 - c23 * R21
    M20 = -s23 * u0 - c23 * R20
    s5 = np.hypot(M02, M12)
    c5 = M22
    th5a = np.arctan2(s5, c5)
    th4a = np.arctan2(-M12, -M02)
    th6a = np.arctan2(-M21, M20)
    sing = s5 < WRIST_SINGULAR_EPS
    near = s5 < WRIST_NEAR_SINGULAR
    if np.any(near & ~sing):
        # theta4 and theta6 from the tiny entries carry round-off ~1e-16 / s5 each; given
        # theta4 (any value is exact up to theta6), theta6 from Rz(theta4)^T M = Ry(-th5) Rz(th6),
        # whose row 1 is (s6, c6, 0) for every theta5
        M00 = c23 * u0 - s23 * R20
        M10 = -v0
        M01 = c23 * u1 - s23 * R21
        M11 = -v1
        c4n, s4n = np.cos(th4a), np.sin(th4a)
        t6n = np.arctan2(-s4n * M00 + c4n * M10, -s4n * M01 + c4n * M11)
        th6a = np.where(near & ~sing, t6n, th6a)
    if np.any(sing):
        M00 = c23 * u0 - s23 * R20
        M10 = -v0
        # theta5 = 0 (or pi): fix theta4, give theta6 the remaining rotation about z
        t4 = np.broadcast_to(sg[3] * np.asarray(theta4_ref, dtype=float) + off[3],
                             lead)[..., None, None]
        t4 = np.broadcast_to(t4, sing.shape)
        t5 = np.where(c5 >= 0.0, 0.0, np.pi)
        # N = Ry(-t5)^T Rz(t4)^T M = Rz(t6)
        c4s, s4s = np.cos(t4), np.sin(t4)
        m00 = c4s * M00 + s4s * M10
        m10 = -s4s * M00 + c4s * M10
        sign = np.where(c5 >= 0.0, 1.0, -1.0)  # Ry(pi) flips x
        t6 = np.arctan2(m10, sign * m00)
        th4a = np.where(sing, t4, th4a)
        th5a = np.where(sing, t5, th5a)
        th6a = np.where(sing, t6, th6a)

    # joint values (q = sign (theta - offset)), wrapped at their own shape, then laid out as
    # (..., 2, 2, 2, 6)
    q = np.empty(lead + (2, 2, 2, 6))
    q[..., 0] = _wrap(sg[0] * (th1 - off[0]))[..., :, None, None]
    q[..., 1] = _wrap(sg[1] * (th2 - off[1]))[..., None]
    q[..., 2] = _wrap(sg[2] * (th3 - off[2]))[..., None]
    q[..., 0, 3] = _wrap(sg[3] * (th4a - off[3]))
    q[..., 1, 3] = _wrap(sg[3] * (th4a + np.pi - off[3]))
    q[..., 0, 4] = _wrap(sg[4] * (th5a - off[4]))
    q[..., 1, 4] = _wrap(sg[4] * (-th5a - off[4]))
    q[..., 0, 5] = _wrap(sg[5] * (th6a - off[5]))
    q[..., 1, 5] = _wrap(sg[5] * (th6a + np.pi - off[5]))
    reach = np.broadcast_to((ok1[..., None] & ok2)[..., None, None], lead + (2, 2, 2))
    return q.reshape(lead + (8, 6)), reach.reshape(lead + (8,))
