"""Serial chains of revolute joints built from Denavit-Hartenberg rows (modified or standard).

All lengths in metres, all angles in radians. Poses are 4x4 homogeneous transforms of the flange
(the last DH frame) expressed in the chain's base frame. Every function is batched: joints
``(..., n)`` in, transforms ``(..., 4, 4)`` out, with no Python loop over poses.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np


class DHConvention(str, Enum):
    """Which DH convention a chain's rows follow."""

    MODIFIED = "modified"  # Craig: T = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)
    STANDARD = "standard"  # T = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)


@dataclass(frozen=True)
class DHRow:
    """One joint's DH parameters.

    For the modified convention ``alpha`` and ``a`` are alpha_{i-1} and a_{i-1} (as Craig and
    Table 1 of Zhang & Ouyang list them); for the standard convention they are alpha_i and a_i.
    ``theta_offset`` is added to the joint variable: theta_i = q_i + theta_offset.
    """

    alpha: float
    a: float
    d: float
    theta_offset: float = 0.0


def _rot_trans(ct, st, ca, sa, a, d, convention: DHConvention) -> np.ndarray:
    """One DH link transform for arrays of cos/sin theta (shape (...,)); returns (..., 4, 4)."""
    shape = np.shape(ct)
    T = np.zeros(shape + (4, 4))
    if convention is DHConvention.MODIFIED:
        T[..., 0, 0] = ct
        T[..., 0, 1] = -st
        T[..., 0, 3] = a
        T[..., 1, 0] = st * ca
        T[..., 1, 1] = ct * ca
        T[..., 1, 2] = -sa
        T[..., 1, 3] = -sa * d
        T[..., 2, 0] = st * sa
        T[..., 2, 1] = ct * sa
        T[..., 2, 2] = ca
        T[..., 2, 3] = ca * d
    else:
        T[..., 0, 0] = ct
        T[..., 0, 1] = -st * ca
        T[..., 0, 2] = st * sa
        T[..., 0, 3] = a * ct
        T[..., 1, 0] = st
        T[..., 1, 1] = ct * ca
        T[..., 1, 2] = -ct * sa
        T[..., 1, 3] = a * st
        T[..., 2, 1] = sa
        T[..., 2, 2] = ca
        T[..., 2, 3] = d
    T[..., 3, 3] = 1.0
    return T


@dataclass(frozen=True)
class DHChain:
    """A serial chain of revolute joints.

    ``T_base`` places the first DH frame in the chain's base frame; ``T_flange`` is appended after
    the last DH frame (identity unless a fixed flange offset is part of the model).
    """

    rows: tuple[DHRow, ...]
    convention: DHConvention = DHConvention.MODIFIED
    T_base: np.ndarray = field(default_factory=lambda: np.eye(4))
    T_flange: np.ndarray = field(default_factory=lambda: np.eye(4))

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.rows)

    def link_transforms(self, q: np.ndarray) -> np.ndarray:
        """T_{i-1,i} for every joint: q (..., n) rad -> (..., n, 4, 4)."""
        q = np.asarray(q, dtype=float)
        if q.shape[-1] != self.n:
            raise ValueError(f"expected joint vectors of length {self.n}, got shape {q.shape}")
        alpha = np.array([r.alpha for r in self.rows])
        a = np.array([r.a for r in self.rows])
        d = np.array([r.d for r in self.rows])
        theta = q + np.array([r.theta_offset for r in self.rows])
        return _rot_trans(np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha), a, d,
                          self.convention)

    def frames(self, q: np.ndarray) -> np.ndarray:
        """Pose of every DH frame 1..n in the base frame: (..., n, 4, 4)."""
        L = self.link_transforms(q)
        out = np.empty_like(L)
        T = np.broadcast_to(self.T_base, L.shape[:-3] + (4, 4))
        for i in range(self.n):  # loop over joints, never over poses
            T = T @ L[..., i, :, :]
            out[..., i, :, :] = T
        return out

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Flange pose in the base frame: q (..., n) rad -> (..., 4, 4), metres."""
        return self.frames(q)[..., -1, :, :] @ self.T_flange

    def joint_axes(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint axes and points on them in the base frame: two arrays (..., n, 3)."""
        F = self.frames(q)
        if self.convention is DHConvention.MODIFIED:
            # joint i turns about z of frame i
            return F[..., :, :3, 2], F[..., :, :3, 3]
        # standard DH: joint i turns about z of frame i-1 (frame 0 = T_base)
        base = np.broadcast_to(self.T_base, F.shape[:-3] + (1, 4, 4))
        prev = np.concatenate([base, F[..., :-1, :, :]], axis=-3)
        return prev[..., :, :3, 2], prev[..., :, :3, 3]

    def jacobian(self, q: np.ndarray, tool: np.ndarray | None = None) -> np.ndarray:
        """Geometric Jacobian of a point fixed to the flange, in the base frame.

        ``tool`` is the point in the flange frame (3,), metres (default the flange origin).
        Returns (..., 6, n): rows 0-2 linear velocity (m/s per rad/s), rows 3-5 angular velocity.
        """
        q = np.asarray(q, dtype=float)
        T = self.fk(q)
        p = T[..., :3, 3]
        if tool is not None:
            p = p + np.einsum("...ij,j->...i", T[..., :3, :3], np.asarray(tool, dtype=float))
        z, o = self.joint_axes(q)
        J = np.empty(q.shape[:-1] + (6, self.n))
        J[..., :3, :] = np.swapaxes(np.cross(z, p[..., None, :] - o), -1, -2)
        J[..., 3:, :] = np.swapaxes(z, -1, -2)
        return J
