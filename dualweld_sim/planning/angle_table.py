"""Torch work and travel angles that change along the seam: a table of knots interpolated by a
C2 cubic spline.

The table gives the work angle w and the travel angle tr (rad, as ``downhand.TorchAngles`` sets
them) at knots along the welded seam, either at arc lengths s (m from the start of the first
welded arc, continuing through the arcs in the order welded) or at fractions of the welded
length (0 = start, 1 = end). Between knots the angles follow ``scipy.interpolate.CubicSpline``
(not-a-knot ends; ``periodic`` for a closed loop, then s wraps modulo the last knot and the
first and last values must agree). Why a cubic spline: it passes exactly through every knot
(the table is met where it is given), it is C2 (the torch's angular velocity and acceleration
are continuous, so r1's joint accelerations have no jumps; PCHIP is only C1) and, unlike a
quintic interpolating spline, it rings little between knots. Beyond the knots (non-periodic) the
end values are held: give knots over the whole seam (``dualweld scene check`` prints its length)
to keep C2 there too.

Ranges (documented and enforced by the scene reader): angles -45..45 deg, 2-200 knots strictly
increasing, s >= 0 (or fractions in [0, 1]). How fast the angle turns sets r1's joint speeds
(d angle / ds times the travel speed): a table turning faster than the torch robot's joints can
follow fails the joint speed / acceleration checks, which name the joint and the time.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

ANGLE_DEG = (-45.0, 45.0)
KNOTS = (2, 200)


@dataclass(frozen=True)
class AngleTable:
    """Knots (K,) (m of arc length, or fractions of the welded length if ``by_fraction``) and the
    work and travel angles (K,) rad at them; ``periodic`` for a closed loop."""

    knots: np.ndarray
    work: np.ndarray
    travel: np.ndarray
    by_fraction: bool = False
    periodic: bool = False

    def __post_init__(self) -> None:
        k = np.asarray(self.knots, float)
        if k.ndim != 1 or len(k) < KNOTS[0] or np.any(np.diff(k) <= 0.0):
            raise ValueError("the knots must be at least 2 strictly increasing values")
        if len(self.work) != len(k) or len(self.travel) != len(k):
            raise ValueError(f"work and travel angles need one value per knot ({len(k)})")
        if self.periodic and (abs(self.work[0] - self.work[-1]) > 1e-12 or
                              abs(self.travel[0] - self.travel[-1]) > 1e-12):
            raise ValueError("a periodic table must end on the values it starts with")

    def _spline(self) -> CubicSpline:
        y = np.stack([self.work, self.travel], axis=-1)
        if len(self.knots) == 2 and not self.periodic:
            # two knots: not-a-knot has nothing to fit; the straight line is the C2 spline
            return CubicSpline(self.knots, y, axis=0, bc_type="natural")
        return CubicSpline(self.knots, y, axis=0,
                           bc_type="periodic" if self.periodic else "not-a-knot")

    def _x(self, s: np.ndarray, length: float) -> np.ndarray:
        x = np.asarray(s, float) / length if self.by_fraction else np.asarray(s, float)
        if self.periodic:
            k0, k1 = self.knots[0], self.knots[-1]
            return k0 + np.mod(x - k0, k1 - k0)
        return np.clip(x, self.knots[0], self.knots[-1])

    def angles(self, s: np.ndarray, length: float, nu: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """(work, travel) (N,) rad at arc lengths s (N,) m along the welded seam of total
        ``length`` (m; used by fraction knots); ``nu`` > 0: their nu-th derivative in s
        (rad/m^nu; zero beyond the ends of a non-periodic table)."""
        s = np.asarray(s, float)
        y = self._spline()(self._x(s, length), nu)
        if nu:
            xr = s / length if self.by_fraction else s
            y = y / (length ** nu if self.by_fraction else 1.0)
            if not self.periodic:
                y[(xr < self.knots[0]) | (xr > self.knots[-1])] = 0.0
        return y[..., 0], y[..., 1]

