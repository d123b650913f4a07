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
    ``theta_offset`` and ``sign`` map the joint variable onto the DH angle:
    theta_i = sign * q_i + theta_offset, with sign = +1 or -1 (-1: the joint turns against the
    DH z axis, e.g. a Fanuc or Motoman joint 3 whose axis points against joint 2's).
    """

    alpha: float
    a: float
    d: float
    theta_offset: float = 0.0
    sign: float = 1.0

    def __post_init__(self) -> None:
        if self.sign not in (1.0, -1.0):
            raise ValueError(f"DH joint sign must be +1 or -1, got {self.sign!r}")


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

    @property
    def signs(self) -> np.ndarray:
        """Per joint +1 or -1 (theta_i = sign_i q_i + offset_i), shape (n,)."""
        return np.array([r.sign for r in self.rows], dtype=float)

    @property
    def offsets(self) -> np.ndarray:
        """Per joint theta offset (rad), shape (n,)."""
        return np.array([r.theta_offset for r in self.rows], dtype=float)

    def theta(self, q: np.ndarray) -> np.ndarray:
        """DH angles of joint vectors q (..., n): sign * q + offset (rad)."""
        return np.asarray(q, dtype=float) * self.signs + self.offsets

    def joints_from_theta(self, theta: np.ndarray) -> np.ndarray:
        """Joint values of DH angles theta (..., n): (theta - offset) * sign (not wrapped)."""
        return (np.asarray(theta, dtype=float) - self.offsets) * self.signs

    def link_transforms(self, q: np.ndarray) -> np.ndarray:
        """T_{i-1,i} for every joint: q (..., n) rad -> (..., n, 4, 4)."""
        q = np.asarray(q, dtype=float)
        if q.shape[-1] != self.n:
            raise ValueError(f"expected joint vectors of length {self.n}, got shape {q.shape}")
        alpha = np.array([r.alpha for r in self.rows])
        a = np.array([r.a for r in self.rows])
        d = np.array([r.d for r in self.rows])
        theta = self.theta(q)
        return _rot_trans(np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha), a, d,
                          self.convention)

    def _columns(self, q: np.ndarray, every: bool, raw: bool = False):
        """Frame columns by the DH recurrence on (3, N) arrays, N = all leading poses flattened.

        Each joint updates the running frame's axes x, y, z and origin p with a handful of
        vector operations (no 4x4 products): modified DH applies Rx(alpha) Tx(a) Rz(theta)
        Tz(d), standard DH Rz(theta) Tz(d) Tx(a) Rx(alpha); zero alpha, a and d are skipped
        (exact). Returns the leading shape and, per frame (all when ``every``, else the last
        only), the tuple (x, y, z, p). For a single joint vector (q of shape (n,)) the columns
        are lists of 3 floats when ``raw`` (see :meth:`_columns_one`), else (3, 1) arrays.
        """
        q = np.asarray(q, dtype=float)
        if q.shape[-1] != self.n:
            raise ValueError(f"expected joint vectors of length {self.n}, got shape {q.shape}")
        lead = q.shape[:-1]
        if not lead:
            cols = self._columns_one(q, every)
            if not raw:
                cols = [tuple(np.array(v)[:, None] for v in f) for f in cols]
            return lead, cols
        theta = q.reshape(-1, self.n).T  # (n, N)
        sg = self.signs
        if np.any(sg != 1.0):
            theta = theta * sg[:, None]
        off = self.offsets
        if np.any(off):
            theta = theta + off[:, None]
        C, S = np.cos(theta), np.sin(theta)
        N = C.shape[1]
        B = np.asarray(self.T_base, dtype=float)
        x, y, z, p = (np.repeat(B[:3, k:k + 1], N, axis=1) for k in range(4))
        modified = self.convention is DHConvention.MODIFIED
        out = []
        for i, r in enumerate(self.rows):
            c, s = C[i], S[i]
            if modified:
                if r.alpha != 0.0:
                    ca, sa = np.cos(r.alpha), np.sin(r.alpha)
                    y, z = ca * y + sa * z, ca * z - sa * y
                if r.a != 0.0:
                    p = p + r.a * x
                x, y = c * x + s * y, c * y - s * x
                if r.d != 0.0:
                    p = p + r.d * z
            else:
                x, y = c * x + s * y, c * y - s * x
                if r.d != 0.0:
                    p = p + r.d * z
                if r.a != 0.0:
                    p = p + r.a * x
                if r.alpha != 0.0:
                    ca, sa = np.cos(r.alpha), np.sin(r.alpha)
                    y, z = ca * y + sa * z, ca * z - sa * y
            if every or i == self.n - 1:
                out.append((x, y, z, p))
        return lead, out

    def _columns_one(self, q: np.ndarray, every: bool) -> list:
        """:meth:`_columns` for one joint vector, on Python floats (numpy's per-call cost
        dominates at N = 1: the closed-loop IK calls this thousands of times). Same recurrence
        and operation order; each frame comes back as a tuple of four [x, y, z] lists."""
        offs = [r.theta_offset for r in self.rows]
        sg = [r.sign for r in self.rows]
        theta = q * np.array(sg) if any(v != 1.0 for v in sg) else q
        theta = theta + np.array(offs) if any(offs) else theta
        C, S = np.cos(theta).tolist(), np.sin(theta).tolist()
        B = np.asarray(self.T_base, dtype=float)
        (x0, x1, x2), (y0, y1, y2), (z0, z1, z2), (p0, p1, p2) = \
            (B[:3, k].tolist() for k in range(4))
        modified = self.convention is DHConvention.MODIFIED
        out = []
        last = self.n - 1
        for i, r in enumerate(self.rows):
            c, s = C[i], S[i]
            al, a, d = r.alpha, r.a, r.d
            if modified:
                if al != 0.0:
                    ca, sa = float(np.cos(al)), float(np.sin(al))
                    y0, y1, y2, z0, z1, z2 = (ca * y0 + sa * z0, ca * y1 + sa * z1,
                                              ca * y2 + sa * z2, ca * z0 - sa * y0,
                                              ca * z1 - sa * y1, ca * z2 - sa * y2)
                if a != 0.0:
                    p0, p1, p2 = p0 + a * x0, p1 + a * x1, p2 + a * x2
                x0, x1, x2, y0, y1, y2 = (c * x0 + s * y0, c * x1 + s * y1, c * x2 + s * y2,
                                          c * y0 - s * x0, c * y1 - s * x1, c * y2 - s * x2)
                if d != 0.0:
                    p0, p1, p2 = p0 + d * z0, p1 + d * z1, p2 + d * z2
            else:
                x0, x1, x2, y0, y1, y2 = (c * x0 + s * y0, c * x1 + s * y1, c * x2 + s * y2,
                                          c * y0 - s * x0, c * y1 - s * x1, c * y2 - s * x2)
                if d != 0.0:
                    p0, p1, p2 = p0 + d * z0, p1 + d * z1, p2 + d * z2
                if a != 0.0:
                    p0, p1, p2 = p0 + a * x0, p1 + a * x1, p2 + a * x2
                if al != 0.0:
                    ca, sa = float(np.cos(al)), float(np.sin(al))
                    y0, y1, y2, z0, z1, z2 = (ca * y0 + sa * z0, ca * y1 + sa * z1,
                                              ca * y2 + sa * z2, ca * z0 - sa * y0,
                                              ca * z1 - sa * y1, ca * z2 - sa * y2)
            if every or i == last:
                out.append(([x0, x1, x2], [y0, y1, y2], [z0, z1, z2], [p0, p1, p2]))
        return out

    @staticmethod
    def _assemble(lead: tuple, cols: list, T_right: np.ndarray | None = None) -> np.ndarray:
        """Homogeneous transforms (..., k, 4, 4) of k frames' columns (optionally @ T_right)."""
        k = len(cols)
        if isinstance(cols[0][0], list):  # one pose (see _columns_one)
            T = np.array([[[x[0], y[0], z[0], p[0]], [x[1], y[1], z[1], p[1]],
                           [x[2], y[2], z[2], p[2]], [0.0, 0.0, 0.0, 1.0]]
                          for x, y, z, p in cols])
            if T_right is not None:
                R = T_right
                M = T[:, :3, :3]
                T[:, :3, :] = (M[:, :, 0:1] * R[0] + M[:, :, 1:2] * R[1] + M[:, :, 2:3] * R[2]
                               + np.concatenate([np.zeros((k, 3, 3)), T[:, :3, 3:]], axis=2))
            return T.reshape(lead + (k, 4, 4))
        N = cols[0][0].shape[1]
        T = np.zeros((N, k, 4, 4))
        for f, (x, y, z, p) in enumerate(cols):
            if T_right is not None:
                R = T_right
                x, y, z, p = (x * R[0, 0] + y * R[1, 0] + z * R[2, 0],
                              x * R[0, 1] + y * R[1, 1] + z * R[2, 1],
                              x * R[0, 2] + y * R[1, 2] + z * R[2, 2],
                              x * R[0, 3] + y * R[1, 3] + z * R[2, 3] + p)
            T[:, f, :3, 0] = x.T
            T[:, f, :3, 1] = y.T
            T[:, f, :3, 2] = z.T
            T[:, f, :3, 3] = p.T
        T[:, :, 3, 3] = 1.0
        return T.reshape(lead + (k, 4, 4))

    def _flange(self) -> np.ndarray | None:
        """T_flange, or None when it is the identity (then it is skipped: exact)."""
        F = np.asarray(self.T_flange, dtype=float)
        return None if np.array_equal(F, np.eye(4)) else F

    def dh_pose(self, T: np.ndarray) -> np.ndarray:
        """A flange pose T (..., 4, 4) in the chain's base frame as the last DH frame in the
        first one: T_base and T_flange taken off (each skipped when it is the identity, so the
        result is then T itself, exactly); what the closed-form solvers work on."""
        T = np.asarray(T, dtype=float)
        eye = np.eye(4)
        if not np.array_equal(self.T_base, eye):
            T = np.linalg.inv(self.T_base) @ T
        if not np.array_equal(self.T_flange, eye):
            T = T @ np.linalg.inv(self.T_flange)
        return T

    def frames(self, q: np.ndarray) -> np.ndarray:
        """Pose of every DH frame 1..n in the base frame: (..., n, 4, 4)."""
        lead, cols = self._columns(q, every=True, raw=True)
        return self._assemble(lead, cols)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Flange pose in the base frame: q (..., n) rad -> (..., 4, 4), metres."""
        lead, cols = self._columns(q, every=False, raw=True)
        return self._assemble(lead, cols, self._flange())[..., 0, :, :]

    def joint_axes(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint axes and points on them in the base frame: two arrays (..., n, 3)."""
        lead, cols = self._columns(q, every=True)
        z, o = self._axes_from_columns(cols)
        n = self.n
        return (np.transpose(z, (2, 0, 1)).reshape(lead + (n, 3)),
                np.transpose(o, (2, 0, 1)).reshape(lead + (n, 3)))

    def _axes_from_columns(self, cols: list) -> tuple[np.ndarray, np.ndarray]:
        """Joint axes z (each in the direction of positive q: the DH z times the joint's sign) and
        points o as (n, 3, N) arrays from every frame's columns."""
        z, o = self._dh_axes_from_columns(cols)
        sg = self.signs
        if np.any(sg != 1.0):
            z = z * sg[:, None, None]
        return z, o

    def _dh_axes_from_columns(self, cols: list) -> tuple[np.ndarray, np.ndarray]:
        """DH z axes and points on them as (n, 3, N) arrays from every frame's columns."""
        if self.convention is DHConvention.MODIFIED:
            # joint i turns about z of frame i
            z = np.stack([c[2] for c in cols])
            o = np.stack([c[3] for c in cols])
        else:
            # standard DH: joint i turns about z of frame i-1 (frame 0 = T_base)
            N = cols[0][0].shape[1]
            B = np.asarray(self.T_base, dtype=float)
            z = np.stack([np.repeat(B[:3, 2:3], N, axis=1)] + [c[2] for c in cols[:-1]])
            o = np.stack([np.repeat(B[:3, 3:4], N, axis=1)] + [c[3] for c in cols[:-1]])
        return z, o

    def jacobian(self, q: np.ndarray, tool: np.ndarray | None = None) -> np.ndarray:
        """Geometric Jacobian of a point fixed to the flange, in the base frame.

        ``tool`` is the point in the flange frame (3,), metres (default the flange origin).
        Returns (..., 6, n): rows 0-2 linear velocity (m/s per rad/s), rows 3-5 angular velocity.
        """
        lead, cols = self._columns(q, every=True)
        x, y, z, p = cols[-1]
        F = self._flange()
        if F is not None:
            p = x * F[0, 3] + y * F[1, 3] + z * F[2, 3] + p
        if tool is not None:
            R = (x, y, z) if F is None else (x * F[0, 0] + y * F[1, 0] + z * F[2, 0],
                                             x * F[0, 1] + y * F[1, 1] + z * F[2, 1],
                                             x * F[0, 2] + y * F[1, 2] + z * F[2, 2])
            t = np.asarray(tool, dtype=float)
            p = p + R[0] * t[0] + R[1] * t[1] + R[2] * t[2]
        zz, o = self._axes_from_columns(cols)  # (n, 3, N)
        v = np.cross(zz, p[None] - o, axis=1)
        N = p.shape[1]
        J = np.empty((N, 6, self.n))
        J[:, :3, :] = np.transpose(v, (2, 1, 0))
        J[:, 3:, :] = np.transpose(zz, (2, 1, 0))
        return J.reshape(lead + (6, self.n))
