"""Rotations and rigid transforms of the generators (numpy arrays, radians, metres)."""
from __future__ import annotations

import numpy as np


def rot_x(t: float) -> np.ndarray:
    """(3, 3) rotation by ``t`` about x."""
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_z(t: float) -> np.ndarray:
    """(3, 3) rotation by ``t`` about z."""
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def translation(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    """(4, 4) pure translation."""
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def std_dh_fixed(d: float, a: float, alpha: float) -> np.ndarray:
    """(4, 4) fixed part Tz(d) Tx(a) Rx(alpha) of a standard-DH link transform."""
    T = np.eye(4)
    T[:3, :3] = rot_x(alpha)
    T[:3, 3] = [a, 0.0, d]
    return T


def mat2quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
                      (R[1, 0] - R[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.empty(4)
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = s / 4
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def rpy(R: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix."""
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation taking +z onto ``direction`` (for URDF cylinders, which lie along local z)."""
    z = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    if np.allclose(z, [0, 0, 1]):
        return np.eye(3)
    if np.allclose(z, [0, 0, -1]):
        return np.diag([1.0, -1.0, -1.0])
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])
