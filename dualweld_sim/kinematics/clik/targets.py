"""Torch frames and the task targets of the closed-loop IK, all in the table frame W.

A sample's targets: the tip position p (m), the set torch frame F (columns u1, u2, a: ``a`` the
torch axis pointing out of the nozzle into the work, ``u1, u2`` the two directions in which an
axis error is measured) and the seam normal n (the downhand task turns it up in world).
"""
from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

#: world up (+z of B), the direction the downhand task turns the seam normal to
WORLD_UP = np.array([0.0, 0.0, 1.0])


class TimedSeam(Protocol):
    """A seam traversed in time t (s) on the workpiece, in W (e.g. ``seams.helix.Helix``)."""

    @property
    def duration(self) -> float:
        """Length of the traversal, s (t runs from 0 to duration)."""

    def position(self, t: np.ndarray | float) -> np.ndarray:
        """Seam point (..., 3) in W, m."""

    def velocity(self, t: np.ndarray | float) -> np.ndarray:
        """d position / dt (..., 3) in W, m/s."""

    def seam_frame(self, t: np.ndarray | float) -> np.ndarray:
        """Seam frame (..., 3, 3) in W, columns: tangent, outward normal, binormal = t x n."""


class TaskTargets(NamedTuple):
    """Targets of one sample (p (3,), F (3, 3), n (3,)) or of N consecutive samples
    (p (N, 3) m, F (N, 3, 3), n (N, 3)), all in W; F's columns are u1, u2, a (see
    :func:`torch_frame`), n the seam normal."""

    p: np.ndarray
    F: np.ndarray
    n: np.ndarray


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about unit axes (..., 3) by one angle (rad)."""
    k = np.asarray(axis, dtype=float)
    K = np.zeros(k.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = k[..., 2], -k[..., 1], k[..., 0]
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def torch_frame(tangent: np.ndarray, normal: np.ndarray, work_angle: float = 0.0,
                travel_angle: float = 0.0) -> np.ndarray:
    """The set torch frame (..., 3, 3), columns (u1, u2, a), of any seam from its unit tangent
    and surface normal (..., 3) in W: ``a = Rot(t, work) Rot(b, travel) (-n)``, b = t x n.

    The frame (tangent, binormal, -normal) is right-handed since t x b = -n. A positive travel
    angle (rad) leans the axis toward +tangent (the torch points ahead: push), a positive work
    angle turns it about the tangent toward -binormal.
    """
    t = np.asarray(tangent, dtype=float)
    n = np.asarray(normal, dtype=float)
    b = np.cross(t, n)
    R = _axis_angle(t, work_angle) @ _axis_angle(b, travel_angle)
    return R @ np.stack([t, b, -n], axis=-1)


def torch_axis_frame(seam: TimedSeam, t: np.ndarray | float, work_angle: float = 0.0,
                     travel_angle: float = 0.0) -> np.ndarray:
    """The set torch frame (..., 3, 3) in W at seam time(s) t (s): :func:`torch_frame` of the
    seam's tangent and normal there."""
    S = seam.seam_frame(t)
    return torch_frame(S[..., 0], S[..., 1], work_angle, travel_angle)


def helix_targets(seam: TimedSeam, tau: np.ndarray | float, work_angle: float = 0.0,
                  travel_angle: float = 0.0) -> TaskTargets:
    """Targets at seam times ``tau`` (N,) s (eq. (14)'s t for the helix, which may be re-timed);
    a scalar tau gives one sample's targets."""
    tau = np.asarray(tau, dtype=float)
    return TaskTargets(p=seam.position(tau), F=torch_axis_frame(seam, tau, work_angle,
                                                                  travel_angle),
                       n=seam.seam_frame(tau)[..., 1])


def seam_targets(p: np.ndarray, tangent: np.ndarray, normal: np.ndarray,
                 work_angle: float = 0.0, travel_angle: float = 0.0) -> TaskTargets:
    """Targets along any seam sampled as points, unit tangents and normals (N, 3) in W."""
    return TaskTargets(p=np.asarray(p, dtype=float),
                       F=torch_frame(tangent, normal, work_angle, travel_angle),
                       n=np.asarray(normal, dtype=float))
