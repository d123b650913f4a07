"""Weaving superimposed on a seam: a lateral offset y(s) of the torch tip across the groove as a
function of seam arc length s (m), in the seam frame's plane the work angle leaves free.

One period (wavelength L) starts on the seam centre line and is, in arc length:

    centre -> right sweep (a), right dwell (dR), right -> centre sweep (a), centre dwell (dC),
    centre -> left sweep (a), left dwell (dL), left -> centre sweep (a), centre dwell (dC)

with a = (L - dL - dR - 2 dC) / 4 > 0. A sweep's shape (centre 0 -> edge 1 over u in [0, 1]):
``zigzag`` linear, ``sine`` sin(pi u / 2) (with no dwell: y = A sin(2 pi s / L)). Left is
+y_S = n x t (the seam frame's y axis turned by the work angle about the travel direction);
right is -y. Dwell times (s) become lengths at the segment's programmed travel speed, and a
frequency f (Hz) a wavelength speed / f: the travel along the seam is never changed. The weave
centre line is the seam: subtracting y(s) * lateral from the woven point gives the seam point.
Ranges: amplitude 0.1-20 mm, wavelength 0.5-200 mm (or frequency 0.05-20 Hz), dwells 0-5 s.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

#: sweep shapes, centre (0) -> edge (1) for u in [0, 1]
SHAPES: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "zigzag": lambda u: u,
    "sine": lambda u: np.sin(0.5 * np.pi * u),
}
AMPLITUDE_MM = (0.1, 20.0)
WAVELENGTH_MM = (0.5, 200.0)
FREQUENCY_HZ = (0.05, 20.0)
DWELL_S = (0.0, 5.0)


@dataclass(frozen=True)
class WeaveSpec:
    """A weave as the scene gives it: shape (a key of SHAPES), amplitude (m), wavelength (m)
    or frequency (Hz) (one of them None), left / centre / right dwell (s)."""

    shape: str
    amplitude: float
    wavelength: float | None
    frequency: float | None
    dwell_left: float = 0.0
    dwell_centre: float = 0.0
    dwell_right: float = 0.0

    def at_speed(self, speed: float) -> "Weave":
        """The weave in arc length for travel at ``speed`` (m/s); ValueError if its dwells
        leave no room for the sweeps."""
        L = self.wavelength if self.wavelength is not None else speed / self.frequency
        w = Weave(self.shape, self.amplitude, L, self.dwell_left * speed,
                  self.dwell_centre * speed, self.dwell_right * speed)
        if w.sweep <= 0.0:
            raise ValueError(f"the dwells ({self.dwell_left:g} + 2 x {self.dwell_centre:g} + "
                             f"{self.dwell_right:g} s at {speed * 1e3:g} mm/s) fill the whole "
                             f"wavelength ({L * 1e3:g} mm): no time is left to sweep")
        return w


@dataclass(frozen=True)
class Weave:
    """A weave in arc length: shape, amplitude A (m), wavelength L (m), dwell lengths (m)."""

    shape: str
    amplitude: float
    wavelength: float
    left: float
    centre: float
    right: float

    @property
    def sweep(self) -> float:
        """Length (m) of each of the four sweeps of a period."""
        return (self.wavelength - self.left - self.right - 2.0 * self.centre) / 4.0

    def offset(self, s: np.ndarray) -> np.ndarray:
        """Lateral offset y (m, + left) at arc lengths s (m) from the weave's start."""
        f = SHAPES[self.shape]
        a = self.sweep
        x = np.mod(np.asarray(s, dtype=float), self.wavelength)
        # breakpoints of one period and the offset (in units of A) on each piece
        b = np.cumsum([0.0, a, self.right, a, self.centre, a, self.left, a, self.centre])
        y = np.zeros_like(x)
        pieces = (lambda u: -f(u), lambda u: -np.ones_like(u), lambda u: -f(1.0 - u),
                  lambda u: np.zeros_like(u), lambda u: f(u), lambda u: np.ones_like(u),
                  lambda u: f(1.0 - u), lambda u: np.zeros_like(u))
        for k, piece in enumerate(pieces):
            m = (x >= b[k]) & (x < b[k + 1])
            if np.any(m):
                u = (x[m] - b[k]) / max(b[k + 1] - b[k], 1e-300)
                y[m] = piece(u)
        return self.amplitude * y


def lateral_in_seam_frame(T_S_T1: np.ndarray) -> np.ndarray:
    """The weave's unit direction (3,) in the seam frame (or (N, 3) for frames (N, 4, 4)):
    across the groove, perpendicular to the travel direction x_S and to the torch axis (the
    torch's z), towards +y_S when the torch stands along -z_S (the plane the work angle leaves
    free)."""
    a = np.asarray(T_S_T1)[..., :3, 2]
    lat = np.cross(np.array([1.0, 0.0, 0.0]), a)
    lat = np.where(lat[..., 1:2] < 0, -lat, lat)
    return lat / np.linalg.norm(lat, axis=-1, keepdims=True)
