"""Closed-form inverse kinematics of 6R arms with the ortho-parallel, spherical-wrist layout.

The layout is the one of Table 1 of Zhang & Ouyang (2012) and of Craig's PUMA 560 (modified DH):

    alpha_{i-1} = 0, -90, 0, -90, +90, -90 deg;  a_0 = a_4 = a_5 = 0;  d_5 = 0

with free a_1 (shoulder offset), a_2, a_3, d_1, d_2 + d_3 (lateral offset), d_4 and d_6 (flange
offset along the last axis). Up to 8 solutions: shoulder (2) x elbow (2) x wrist flip (2).
All arrays are batched over leading axes; lengths in metres, angles in radians.
"""
from __future__ import annotations

import numpy as np

from .dh import DHChain, DHConvention

_EXPECTED_ALPHA = np.deg2rad([0.0, -90.0, 0.0, -90.0, 90.0, -90.0])
#: below this |sin(theta5)| the wrist is treated as singular (theta4 + theta6 only is defined)
WRIST_SINGULAR_EPS = 1e-12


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


def _wrap(x: np.ndarray) -> np.ndarray:
    """Angles to (-pi, pi]."""
    return np.pi - np.mod(np.pi - x, 2.0 * np.pi)


def ik_all(chain: DHChain, T: np.ndarray, theta4_ref: np.ndarray | float = 0.0
           ) -> tuple[np.ndarray, np.ndarray]:
    """All closed-form solutions for flange poses ``T`` (..., 4, 4) in the chain's base frame.

    Returns ``q`` (..., 8, 6) in (-pi, pi] and ``reachable`` (..., 8): False where that branch
    does not reach the pose (no joint-range check here). At a wrist singularity theta4 is set to
    ``theta4_ref`` (joint value, rad) and theta6 takes the rest of the rotation.
    """
    T = np.asarray(T, dtype=float)
    Tdh = np.linalg.inv(chain.T_base) @ T @ np.linalg.inv(chain.T_flange)
    rows = chain.rows
    a1, a2, a3 = rows[1].a, rows[2].a, rows[3].a
    d1, D, d4, d6 = rows[0].d, rows[1].d + rows[2].d, rows[3].d, rows[5].d
    off = np.array([r.theta_offset for r in rows])
    lead = T.shape[:-2]

    R = Tdh[..., :3, :3]
    pc = Tdh[..., :3, 3] - d6 * R[..., :, 2]  # wrist centre
    px, py, pz = pc[..., 0], pc[..., 1], pc[..., 2]

    # shoulder: Rz(-theta1) (px, py) = (X1, D)
    rho2 = px * px + py * py
    disc1 = rho2 - D * D
    ok1 = disc1 >= -1e-18
    s = np.sqrt(np.maximum(disc1, 0.0))
    X1 = np.stack([s, -s], axis=-1)  # (..., 2)
    th1 = np.arctan2(py, px)[..., None] - np.arctan2(D, X1)

    # elbow: planar two-link in the arm plane
    X = X1 - a1
    Y = -(pz - d1)[..., None] * np.ones(2)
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
    th1 = np.broadcast_to(th1[..., None], th3.shape)

    # R_0_3 of each arm solution; M = Rx(+90) R_0_3^T R = Rz(th4) Ry(-th5) Rz(th6)
    c1, s1 = np.cos(th1), np.sin(th1)
    c23, s23 = np.cos(th2 + th3), np.sin(th2 + th3)
    # R_0_3 = Rz(th1) Rx(-90) Rz(th2 + th3); columns x3, y3, z3
    R03 = np.empty(th3.shape + (3, 3))
    R03[..., 0, 0] = c1 * c23
    R03[..., 0, 1] = -c1 * s23
    R03[..., 0, 2] = -s1
    R03[..., 1, 0] = s1 * c23
    R03[..., 1, 1] = -s1 * s23
    R03[..., 1, 2] = c1
    R03[..., 2, 0] = -s23
    R03[..., 2, 1] = -c23
    R03[..., 2, 2] = 0.0
    R36 = np.swapaxes(R03, -1, -2) @ R[..., None, None, :, :]
    # Rx(+90) applied on the left: rows (x, y, z) -> (x, -z, y)
    M = np.stack([R36[..., 0, :], -R36[..., 2, :], R36[..., 1, :]], axis=-2)
    s5 = np.hypot(M[..., 0, 2], M[..., 1, 2])
    c5 = M[..., 2, 2]
    th5a = np.arctan2(s5, c5)
    th4a = np.arctan2(-M[..., 1, 2], -M[..., 0, 2])
    th6a = np.arctan2(-M[..., 2, 1], M[..., 2, 0])
    sing = s5 < WRIST_SINGULAR_EPS
    if np.any(sing):
        # theta5 = 0 (or pi): fix theta4, give theta6 the remaining rotation about z
        t4 = np.broadcast_to(np.asarray(theta4_ref, dtype=float) + off[3], lead)[..., None, None]
        t4 = np.broadcast_to(t4, sing.shape)
        t5 = np.where(c5 >= 0.0, 0.0, np.pi)
        # N = Ry(-t5)^T Rz(t4)^T M = Rz(t6)
        c4s, s4s = np.cos(t4), np.sin(t4)
        m00 = c4s * M[..., 0, 0] + s4s * M[..., 1, 0]
        m10 = -s4s * M[..., 0, 0] + c4s * M[..., 1, 0]
        sign = np.where(c5 >= 0.0, 1.0, -1.0)  # Ry(pi) flips x
        t6 = np.arctan2(m10, sign * m00)
        th4a = np.where(sing, t4, th4a)
        th5a = np.where(sing, t5, th5a)
        th6a = np.where(sing, t6, th6a)
    th4 = np.stack([th4a, th4a + np.pi], axis=-1)
    th5 = np.stack([th5a, -th5a], axis=-1)
    th6 = np.stack([th6a, th6a + np.pi], axis=-1)

    def full(x: np.ndarray) -> np.ndarray:
        return np.broadcast_to(x[..., None], th4.shape)

    theta = np.stack([full(th1), full(th2), full(th3), th4, th5, th6], axis=-1)
    q = _wrap(theta - off).reshape(lead + (8, 6))
    reach = np.broadcast_to((ok1[..., None] & ok2)[..., None, None], lead + (2, 2, 2))
    return q, reach.reshape(lead + (8,))
