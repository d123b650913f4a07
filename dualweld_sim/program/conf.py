"""Arm configurations as controllers name them, from joints (rad) of a 6R arm with a spherical
wrist (any DH convention; geometry from ``DHChain.joint_axes`` / ``frames``).

Three bits tell the IK branch apart (ABB's cfx, KUKA's Status use the same three facts):

* ``behind``: the wrist centre is behind axis 1 (along the arm's forward direction, the x axis
  of DH frame 1);
* ``under``: the wrist centre is on the far side of the lower arm (the line from axis 2 to axis
  3) from where it is with the lower arm upright and the wrist in front (the elbow branch);
* ``wrist``: axis 5 is negative (the wrist flip).

ABB (confdata, RobotWare 6): cf1, cf4, cf6 are the quadrants floor(q / 90 deg) of axes 1, 4 and
6, cfx = 4 behind + 2 under + wrist (0: front, front, axis 5 positive ... 7: behind, behind,
negative, the table of ABB's confdata). KUKA (KSS 8): Status S = behind + 2 under + 4 wrist,
Turn T has bit k-1 set where axis k is negative. Axis signs are those of our DH models.
"""
from __future__ import annotations

import numpy as np

from ..kinematics.dh import DHChain


def branch_bits(chain: DHChain, q: np.ndarray) -> np.ndarray:
    """(behind, under, wrist) as 0/1 ints (..., 3) for joints q (..., 6) rad."""
    q = np.asarray(q, dtype=float)
    z, o = chain.joint_axes(q)                      # (..., 6, 3)
    f = chain.frames(q)[..., 0, :3, 0]              # forward: x of DH frame 1
    w = o[..., 4, :]                                # wrist centre on axis 5
    behind = np.einsum("...i,...i->...", w - o[..., 0, :], f) < 0.0
    n2 = z[..., 1, :]
    side = np.einsum("...i,...i->...", n2, np.cross(o[..., 2, :] - o[..., 1, :], w - o[..., 1, :]))
    ref = np.einsum("...i,...i->...", n2, np.cross(z[..., 0, :], f))
    under = side * ref < 0.0
    wrist = q[..., 4] < 0.0
    return np.stack([behind, under, wrist], axis=-1).astype(int)


def quadrant(angle: np.ndarray) -> np.ndarray:
    """ABB's quadrant number floor(angle / 90 deg) (0 for 0..90 deg, -1 for -90..0 deg)."""
    return np.floor(np.asarray(angle, dtype=float) / (np.pi / 2) + 1e-12).astype(int)


def abb_confdata(chain: DHChain, q: np.ndarray, table: BranchTable | None = None
                 ) -> tuple[int, int, int, int]:
    """[cf1, cf4, cf6, cfx] of one joint vector q (6,) rad (its bits from ``table`` if given)."""
    b = branch_bits(chain, q) if table is None else table(q)
    cfx = int(4 * b[0] + 2 * b[1] + b[2])
    return int(quadrant(q[0])), int(quadrant(q[3])), int(quadrant(q[5])), cfx


class BranchTable:
    """Branch bits of many joint vectors computed at once (one batched forward kinematics):
    ``table(q)`` gives :func:`branch_bits` of a q (6,) given at construction, and computes any
    other on the spot. The writers build one per program, so that each target's confdata does
    not cost a forward kinematics of its own."""

    def __init__(self, chain: DHChain, Q: np.ndarray):
        self.chain = chain
        Q = np.asarray(Q, dtype=float).reshape(-1, 6)
        bits = branch_bits(chain, Q) if len(Q) else np.zeros((0, 3), dtype=int)
        self._bits = {q.tobytes(): b for q, b in zip(Q, bits)}

    def __call__(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        b = self._bits.get(q.tobytes())
        return branch_bits(self.chain, q) if b is None else b


def bits_of_cfx(cfx: int) -> tuple[int, int, int]:
    """(behind, under, wrist) of an ABB cfx (0..7)."""
    return (cfx >> 2) & 1, (cfx >> 1) & 1, cfx & 1


def kuka_status_turn(chain: DHChain, q: np.ndarray, table: BranchTable | None = None
                     ) -> tuple[int, int]:
    """(S, T) of one joint vector q (6,) rad (its bits from ``table`` if given)."""
    b = branch_bits(chain, q) if table is None else table(q)
    s = int(b[0] + 2 * b[1] + 4 * b[2])
    t = int(sum(1 << k for k in range(6) if q[k] < 0.0))
    return s, t


def bits_of_status(s: int) -> tuple[int, int, int]:
    """(behind, under, wrist) of a KUKA Status."""
    return s & 1, (s >> 1) & 1, (s >> 2) & 1
