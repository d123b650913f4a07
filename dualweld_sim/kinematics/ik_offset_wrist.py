"""Closed-form inverse kinematics of 6R arms with the Universal Robots layout (offset wrist).

The layout (modified DH, Craig), as published for the UR-5/UR-10 by Hawkins (2013), "Analytic
inverse kinematics for the Universal Robots UR-5/UR-10 arms", here for any signs:

    alpha_{i-1} = 0, +-90, 0, 0, +-90, +-90 deg;  a_0 = a_4 = a_5 = 0;  a_2, a_3 != 0

with free d_1, a_1, d_2 + d_3 + d_4 (the lateral offset D of the three parallel axes 2, 3, 4),
d_5, d_6, joint offsets and joint signs. Joints 2-4 form a planar arm; the wrist is not
spherical (axes 4, 5, 6 do not meet), so the shoulder angle comes from the position of the
point on axis 5 and the wrist angles from the orientation before the planar arm is solved.

Up to 8 solutions: shoulder (2) x wrist (2: theta5 = +-) x elbow (2). Batched over leading
axes with no Python loop over poses; lengths in metres, angles in radians. Derivation (frames
as the modified-DH recurrence builds them; n = z_2 = z_3 = z_4 = -sigma y_1):

* the point p5 = p6 - d6 z6 on axis 5 satisfies n . p5 = D  ->  theta1 (2);
* n . z6 = -tau4 tau5 cos(theta5)  ->  theta5 (2, +-);
* n . x6 = tau4 s5 c6, n . y6 = -tau4 s5 s6  ->  theta6 (free at s5 = 0: taken from the
  reference, see :func:`ik_all`);
* z5 = tau5 (s6 x6 + c6 y6), y4 = -tau4 z5, x4 = y4 x n  ->  theta2 + theta3 + theta4;
* p4 = p5 - d5 z5 and the planar two-link arm a2, a3  ->  theta3 (2), theta2, then theta4.
"""
from __future__ import annotations

import numpy as np

from ..transforms import wrap_angle as _wrap
from .dh import DHChain, DHConvention

#: below this |sin(theta5)| the wrist is singular (axes 2-4 and 6 parallel: theta6 is free)
WRIST_SINGULAR_EPS = 1e-12
#: index of the joint whose value is free at the wrist singularity
FREE_JOINT = 5
_TOL = 1e-12


def _is(x: float, v: float) -> bool:
    return abs(x - v) < _TOL


def check_layout(chain: DHChain) -> None:
    """Raise ValueError unless ``chain`` has the offset-wrist (UR) layout this solver handles."""
    if chain.convention is not DHConvention.MODIFIED or chain.n != 6:
        raise ValueError("offset-wrist closed-form IK needs a 6-joint chain in modified DH")
    r = chain.rows
    alpha = np.rad2deg([row.alpha for row in r])
    bad = []
    right = np.pi / 2
    if not (_is(r[0].alpha, 0.0) and _is(abs(r[1].alpha), right) and _is(r[2].alpha, 0.0)
            and _is(r[3].alpha, 0.0) and _is(abs(r[4].alpha), right)
            and _is(abs(r[5].alpha), right)):
        bad.append(f"alpha={alpha.round(6).tolist()} deg, needs 0, +-90, 0, 0, +-90, +-90")
    if abs(r[0].a) > _TOL or abs(r[4].a) > _TOL or abs(r[5].a) > _TOL:
        bad.append("a_0, a_4 and a_5 must be 0")
    if abs(r[2].a) <= _TOL or abs(r[3].a) <= _TOL:
        bad.append("a_2 and a_3 must not be 0 (the planar arm of joints 2-4)")
    if bad:
        raise ValueError("chain is not an offset-wrist (UR) layout: " + "; ".join(bad))



def ik_all(chain: DHChain, T: np.ndarray, free_ref: np.ndarray | float = 0.0
           ) -> tuple[np.ndarray, np.ndarray]:
    """All closed-form solutions for flange poses ``T`` (..., 4, 4) in the chain's base frame.

    Returns ``q`` (..., 8, 6) in (-pi, pi] (branch index = 4 shoulder + 2 wrist + elbow) and
    ``reachable`` (..., 8): False where that branch does not reach the pose (no joint-range
    check). At the wrist singularity (sin theta5 = 0) joint 6 is set to ``free_ref`` (joint
    value, rad) and the planar arm takes the rest of the rotation.
    """
    T = np.asarray(T, dtype=float)
    Tdh = chain.dh_pose(T)
    r = chain.rows
    sig = 1.0 if r[1].alpha > 0 else -1.0
    tau4 = 1.0 if r[4].alpha > 0 else -1.0
    tau5 = 1.0 if r[5].alpha > 0 else -1.0
    d1, a1, a2, a3 = r[0].d, r[1].a, r[2].a, r[3].a
    D = r[1].d + r[2].d + r[3].d
    d5, d6 = r[4].d, r[5].d
    off, sg = chain.offsets, chain.signs
    lead = T.shape[:-2]

    x6 = [Tdh[..., k, 0] for k in range(3)]
    y6 = [Tdh[..., k, 1] for k in range(3)]
    z6 = [Tdh[..., k, 2] for k in range(3)]
    p5 = [Tdh[..., k, 3] - d6 * z6[k] for k in range(3)]

    # shoulder: sigma (s1 p5x - c1 p5y) = D
    rho2 = p5[0] * p5[0] + p5[1] * p5[1]
    disc = rho2 - D * D
    ok1 = disc >= -1e-18
    w = np.sqrt(np.maximum(disc, 0.0))
    psi = np.arctan2(p5[1], p5[0])
    th1 = psi[..., None] + np.arctan2(sig * D, np.stack([w, -w], axis=-1))  # (..., 2)
    c1, s1 = np.cos(th1), np.sin(th1)
    # n = sigma (s1, -c1, 0): the direction of axes 2, 3, 4
    nx, ny = sig * s1, -sig * c1

    def along_n(v):
        return nx * v[0][..., None] + ny * v[1][..., None]

    nz6, nx6, ny6 = along_n(z6), along_n(x6), along_n(y6)  # (..., 2)
    # wrist: c5 = -tau4 tau5 (n . z6), |s5| = |n x z6|
    c5 = -tau4 * tau5 * nz6
    cx = ny * z6[2][..., None]
    cy = -nx * z6[2][..., None]
    cz = nx * z6[1][..., None] - ny * z6[0][..., None]
    h = np.sqrt(cx * cx + cy * cy + cz * cz)
    th5p = np.arctan2(h, c5)
    th5 = np.stack([th5p, -th5p], axis=-1)                     # (..., 2 shoulder, 2 wrist)
    th6p = np.arctan2(-tau4 * ny6, tau4 * nx6)
    th6 = np.stack([th6p, th6p + np.pi], axis=-1)
    sing = h < WRIST_SINGULAR_EPS
    if np.any(sing):
        t6 = np.broadcast_to(sg[5] * np.asarray(free_ref, dtype=float) + off[5], lead)
        t6 = np.broadcast_to(t6[..., None, None], th6.shape)
        th6 = np.where(sing[..., None], t6, th6)
    c6, s6 = np.cos(th6), np.sin(th6)
    # z5 = tau5 (s6 x6 + c6 y6); y4 = -tau4 z5; x4 = y4 x n
    z5 = [tau5 * (s6 * x6[k][..., None, None] + c6 * y6[k][..., None, None]) for k in range(3)]
    y4 = [-tau4 * z for z in z5]
    nxe, nye = nx[..., None], ny[..., None]
    x4x = -y4[2] * nye
    x4y = y4[2] * nxe
    x4z = y4[0] * nye - y4[1] * nxe
    c1e, s1e = c1[..., None], s1[..., None]
    th234 = np.arctan2(sig * x4z, c1e * x4x + s1e * x4y)       # (..., 2, 2)
    # planar arm: p4 = p5 - d5 z5; X = (p4 - p1) . x1 - a1, Y = sigma (p4z - d1)
    p4x = p5[0][..., None, None] - d5 * z5[0]
    p4y = p5[1][..., None, None] - d5 * z5[1]
    p4z = p5[2][..., None, None] - d5 * z5[2]
    X = c1e * p4x + s1e * p4y - a1
    Y = sig * (p4z - d1)
    K = (X * X + Y * Y - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
    ok3 = np.abs(K) <= 1.0 + 1e-12
    ac = np.arccos(np.clip(K, -1.0, 1.0))
    th3 = np.stack([ac, -ac], axis=-1)                          # (..., 2, 2, 2 elbow)
    c3, s3 = np.cos(th3), np.sin(th3)
    th2 = np.arctan2(Y, X)[..., None] - np.arctan2(a3 * s3, a2 + a3 * c3)
    th4 = th234[..., None] - th2 - th3

    q = np.empty(lead + (2, 2, 2, 6))
    q[..., 0] = _wrap(sg[0] * (th1 - off[0]))[..., :, None, None]
    q[..., 1] = _wrap(sg[1] * (th2 - off[1]))
    q[..., 2] = _wrap(sg[2] * (th3 - off[2]))
    q[..., 3] = _wrap(sg[3] * (th4 - off[3]))
    q[..., 4] = _wrap(sg[4] * (th5 - off[4]))[..., None]
    q[..., 5] = _wrap(sg[5] * (th6 - off[5]))[..., None]
    reach = np.broadcast_to((ok1[..., None, None] & ok3)[..., None], lead + (2, 2, 2))
    return q.reshape(lead + (8, 6)), reach.reshape(lead + (8,))
