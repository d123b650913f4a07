"""Seam curves with moving frames, and their arc-length parametrisation."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np
from scipy.interpolate import CubicSpline


@dataclass(frozen=True)
class SeamFrames:
    """Samples of a seam in ``work_frame``: arc length s (N,) m, point p, unit tangent t and unit
    surface normal n (N, 3); n is orthogonal to t (the groove bisector where two surfaces meet)."""

    s: np.ndarray
    p: np.ndarray
    t: np.ndarray
    n: np.ndarray

    @property
    def length(self) -> float:
        return float(self.s[-1] - self.s[0])

    def rotations(self) -> np.ndarray:
        """Seam frames as rotations (N, 3, 3): x = tangent, z = normal, y = z x x."""
        y = np.cross(self.n, self.t)
        return np.stack([self.t, y, self.n], axis=-1)

    def poses(self) -> np.ndarray:
        """Seam frames as poses in work_frame (N, 4, 4)."""
        T = np.zeros((len(self.s), 4, 4))
        T[:, :3, :3] = self.rotations()
        T[:, :3, 3] = self.p
        T[:, 3, 3] = 1.0
        return T


class Seam(Protocol):
    """A seam: a curve u in [u0, u1] on the part with its point and surface normal."""

    name: str
    u_range: tuple[float, float]

    def point(self, u: np.ndarray) -> np.ndarray:
        """Points (N, 3) in work_frame, metres."""

    def normal(self, u: np.ndarray) -> np.ndarray:
        """Unit surface normals (N, 3) in work_frame (pointing out of the part)."""


def _orthonormalise(t: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = t / np.linalg.norm(t, axis=-1, keepdims=True)
    n = n - np.sum(n * t, axis=-1, keepdims=True) * t
    return t, n / np.linalg.norm(n, axis=-1, keepdims=True)


@dataclass(frozen=True)
class ParametricSeam:
    """A seam from numpy callables: point(u) -> (N, 3) and normal(u) -> (N, 3), work_frame."""

    name: str
    u_range: tuple[float, float]
    point_fn: Callable[[np.ndarray], np.ndarray]
    normal_fn: Callable[[np.ndarray], np.ndarray]

    def point(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(self.point_fn(np.asarray(u, dtype=float)), dtype=float)

    def normal(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(self.normal_fn(np.asarray(u, dtype=float)), dtype=float)


def resample_arclength(seam: Seam, s_query: np.ndarray | None = None, n_dense: int = 20001,
                       spacing: float | None = None) -> SeamFrames:
    """Sample ``seam`` at arc lengths ``s_query`` (m from the start) or every ``spacing`` m.

    The curve is sampled densely in its parameter, arc length integrated with the trapezoid
    rule and inverted by a monotone cubic spline; tangents are derivatives of the point spline
    with respect to arc length.
    """
    u0, u1 = seam.u_range
    u = np.linspace(u0, u1, n_dense)
    p = seam.point(u)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    length = s[-1]
    if length <= 0.0:
        raise ValueError(f"seam {seam.name!r} has zero length")
    if s_query is None:
        if spacing is None:
            raise ValueError("give s_query or spacing")
        count = max(2, int(np.ceil(length / spacing)) + 1)
        s_query = np.linspace(0.0, length, count)
    s_query = np.clip(np.asarray(s_query, dtype=float), 0.0, length)
    # refine the arc length with a spline of the points in u (error ~ h^4 rather than h^2)
    pu = CubicSpline(u, p, axis=0)
    speed = np.linalg.norm(pu(u, 1), axis=1)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))])
    u_of_s = CubicSpline(s, u)
    uq = u_of_s(np.clip(s_query, 0.0, s[-1]))
    dp = pu(uq, 1)
    t = dp / np.linalg.norm(dp, axis=1, keepdims=True)
    t, n = _orthonormalise(t, seam.normal(uq))
    return SeamFrames(s=np.asarray(s_query), p=seam.point(uq), t=t, n=n)
