"""The helix seam of My et al., eq. (14): fixed on the tube, in the positioner table frame W.

Its parameter is the paper's time t (s): the seam is traversed at constant speed over
``[0, duration]``. Besides the time-based view (position, velocity, seam frame) it is a
:class:`~dualweld_sim.seams.base.Seam` over ``u = t``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Helix:
    """Eq. (14): ``x = feed t + x0, y = r sin(omega t), z = r cos(omega t)`` in W (m, s).

    The helix lies on the cylinder of radius ``radius`` about x_W; its outward surface normal is
    the radial direction ``(0, y, z) / r``.
    """

    radius: float = 0.3
    omega: float = np.pi / 2
    feed: float = 0.02
    x0: float = 0.01
    duration: float = 8.0
    name: str = "helix"

    def position(self, t: np.ndarray | float) -> np.ndarray:
        """Seam point (..., 3) in W, m."""
        t = np.asarray(t, dtype=float)
        return np.stack([self.feed * t + self.x0, self.radius * np.sin(self.omega * t),
                         self.radius * np.cos(self.omega * t)], axis=-1)

    def velocity(self, t: np.ndarray | float) -> np.ndarray:
        """d position / dt (..., 3) in W, m/s."""
        t = np.asarray(t, dtype=float)
        rw = self.radius * self.omega
        return np.stack([np.full_like(t, self.feed), rw * np.cos(self.omega * t),
                         -rw * np.sin(self.omega * t)], axis=-1)

    def seam_frame(self, t: np.ndarray | float) -> np.ndarray:
        """Seam frame (..., 3, 3) in W, columns: tangent, outward normal, binormal = t x n."""
        t = np.asarray(t, dtype=float)
        tan = self.velocity(t)
        tan = tan / np.linalg.norm(tan, axis=-1, keepdims=True)
        nrm = np.stack([np.zeros_like(t), np.sin(self.omega * t), np.cos(self.omega * t)], -1)
        return np.stack([tan, nrm, np.cross(tan, nrm)], axis=-1)

    # --- the Seam protocol (u = t) ---------------------------------------------------------
    @property
    def u_range(self) -> tuple[float, float]:
        """The parameter range: helix time 0 .. duration (s)."""
        return 0.0, float(self.duration)

    def point(self, u: np.ndarray) -> np.ndarray:
        """Seam points (N, 3) in W (the workpiece frame of this cell), m, at helix times u."""
        return self.position(u)

    def normal(self, u: np.ndarray) -> np.ndarray:
        """Outward unit surface normals (N, 3) in W at helix times u."""
        return self.seam_frame(u)[..., 1]
