"""The oval mitre seams of the segmented right-angle bend of Zhang & Ouyang (2012), eq. (12)-(13).

The pipe is a "lobster-back" bend of straight sections (Figs. 9-10): the bend axis is work_frame's
z axis, the centreline bends in its XY plane, and the seam between two sections lies in the
mitre plane through the z axis at polar angle m. Two cylinders of diameter d whose axes are tilted
by +-alpha from the mitre plane's normal meet there, so the seam is the ellipse

    in mitre coordinates (radial e_r, z):  r = R / cos(alpha) - cos(phi) d / (2 cos(alpha)),
                                           z = sin(phi) d / 2,          phi in [0, 2 pi)

phi = 0 at the inner point (nearest the bend axis), pi / 2 on top (+z), pi at the outer point.
The clockwise arc of eq. (12) is phi in [0, pi], the counter-clockwise arc of eq. (13) continues
from the outer point over the bottom, phi in [pi, 2 pi].

Departure from the paper: eq. (12) turns the torch by Y(pi/2 + pi t/T), i.e. along the normal of
the circle of the parameter angle. We use the true surface normal at the seam, the bisector of the
two cylinders' normals, (-cos(phi) cos(alpha), 0, sin(phi)) normalised in (e_r, e_m, z); it
differs from the paper's by up to about 1 deg at alpha = 15 deg.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MitreOvalSeam:
    """One oval mitre seam (or an arc of it), in work_frame, metres and radians."""

    name: str
    bend_radius: float          # R
    diameter: float             # d
    mitre_angle: float          # m: polar angle of the mitre plane about work_frame z
    alpha: float                # half the angle between neighbouring sections' axes
    u_range: tuple[float, float] = (0.0, np.pi)   # phi range

    def _basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c, s = np.cos(self.mitre_angle), np.sin(self.mitre_angle)
        e_r = np.array([c, s, 0.0])          # radial direction in the mitre plane
        e_m = np.array([-s, c, 0.0])         # normal of the mitre plane
        return e_r, e_m, np.array([0.0, 0.0, 1.0])

    def point(self, u: np.ndarray) -> np.ndarray:
        phi = np.asarray(u, dtype=float)
        e_r, _, e_z = self._basis()
        ca = np.cos(self.alpha)
        r = self.bend_radius / ca - np.cos(phi) * self.diameter / (2.0 * ca)
        z = np.sin(phi) * self.diameter / 2.0
        return r[:, None] * e_r + z[:, None] * e_z

    def normal(self, u: np.ndarray) -> np.ndarray:
        phi = np.asarray(u, dtype=float)
        e_r, _, e_z = self._basis()
        nr = -np.cos(phi) * np.cos(self.alpha)
        nz = np.sin(phi)
        n = nr[:, None] * e_r + nz[:, None] * e_z
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def arc(self, which: int) -> "MitreOvalSeam":
        """Arc 1 (clockwise, phi 0..pi, eq. 12) or arc 2 (counter-clockwise, phi pi..2 pi, eq. 13)."""
        if which not in (1, 2):
            raise ValueError("arc is 1 or 2")
        lo = 0.0 if which == 1 else np.pi
        return MitreOvalSeam(f"{self.name}_arc{which}", self.bend_radius, self.diameter,
                             self.mitre_angle, self.alpha, (lo, lo + np.pi))
