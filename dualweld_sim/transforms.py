"""Homogeneous transforms: construction and inversion, batched over leading axes (m, rad)."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def wrap_angle(x: np.ndarray) -> np.ndarray:
    """Angles (rad) wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - x, 2.0 * np.pi)


def make(R: np.ndarray | None = None, p: np.ndarray | None = None) -> np.ndarray:
    """4x4 (or (..., 4, 4)) transform from rotation R (..., 3, 3) and translation p (..., 3)."""
    R = np.eye(3) if R is None else np.asarray(R, dtype=float)
    p = np.zeros(3) if p is None else np.asarray(p, dtype=float)
    lead = np.broadcast_shapes(R.shape[:-2], p.shape[:-1])
    T = np.zeros(lead + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def inv(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms (..., 4, 4)."""
    T = np.asarray(T, dtype=float)
    R = np.swapaxes(T[..., :3, :3], -1, -2)
    return make(R, -np.einsum("...ij,...j->...i", R, T[..., :3, 3]))


def rot(axis: str, angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) about a principal axis 'x', 'y' or 'z' by angle (rad)."""
    return Rotation.from_euler(axis, angle).as_matrix()


def from_xyz_rpy(xyz: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    """Transform from a translation (m) and fixed-axis roll-pitch-yaw X, Y, Z (rad): R = Z Y X."""
    return make(Rotation.from_euler("xyz", rpy).as_matrix(), xyz)


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (rad) between vectors a and b (..., 3), robust near 0 and pi."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Rotation angle (rad) of rotation matrices (..., 3, 3)."""
    c = (np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0
    w = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                  R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    return np.arctan2(np.linalg.norm(w, axis=-1) / 2.0, c)


def checked_rigid(name: str, T) -> np.ndarray:
    """T as a float (4, 4) array if it is a finite rigid transform, else InputError naming it."""
    from .errors import InputError

    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError(f"{name} must be a finite 4x4 transform, got shape {T.shape}")
    R = T[:3, :3]
    if (not np.allclose(T[3], [0, 0, 0, 1], atol=1e-12)
            or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) <= 0):
        raise InputError(f"{name} is not a rigid transform (rotation not orthonormal within "
                         f"1e-6, or bottom row not 0 0 0 1): {T.tolist()}")
    return T
