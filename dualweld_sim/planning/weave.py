"""Weaving superimposed on a seam: a lateral offset y(s) of the torch tip across the groove as a
function of seam arc length s (m), in the seam frame's plane the work angle leaves free.

One period (wavelength L) starts on the seam centre line and is, in arc length:

    centre -> right sweep (a), right dwell (dR), right -> centre sweep (a), centre dwell (dC),
    centre -> left sweep (a), left dwell (dL), left -> centre sweep (a), centre dwell (dC)

with a = (L - dL - dR - 2 dC) / 4 > 0. A sweep's shape (centre 0 -> edge 1 over u in [0, 1]):
``zigzag`` linear, ``sine`` sin(pi u / 2) (with no dwell: y = A sin(2 pi s / L)). Two shapes
also move the tip along the seam by x(s) (+ ahead of the seam point, along its tangent), in
the plane of the travel direction and the weave direction:

- ``triangle``: across the groove as zigzag; the tip travels out to an edge at twice the
  travel speed (x: 0 -> a), rides the dwell with the seam point (x = a) and returns to the
  centre across the seam (x: a -> 0, the tip still along the seam): seen in the seam frame
  the tip draws triangles (ABB's triangular weave). x = 0 on the centre line.
- ``circle``: the tip circles in that plane, y = -A sin(phi), x = A (1 - cos(phi)), phi
  running 0 -> 2 pi over a period (a quarter turn per sweep, held in the dwells): the circle's
  centre rides A ahead of the seam point, so the tip starts on it (x = y = 0 at phi = 0).

The travel of the weave's carrier (the seam point) along the seam is the programmed speed in
every shape; x is the tip's own motion about it. Left is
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

#: sweep shapes across the groove, centre (0) -> edge (1) for u in [0, 1]
SHAPES: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "zigzag": lambda u: u,
    "sine": lambda u: np.sin(0.5 * np.pi * u),
    "triangle": lambda u: u,
    "circle": lambda u: np.sin(0.5 * np.pi * u),
}


def _along_triangle(k: int, u: np.ndarray, a: float, A: float) -> np.ndarray:
    """x (m) on piece k of a period (see the module): out at twice the speed, back across."""
    return {0: a * u, 1: np.full_like(u, a), 2: a * (1.0 - u), 3: np.zeros_like(u),
            4: a * u, 5: np.full_like(u, a), 6: a * (1.0 - u), 7: np.zeros_like(u)}[k]


def _along_circle(k: int, u: np.ndarray, a: float, A: float) -> np.ndarray:
    """x (m) on piece k: A (1 - cos phi), phi a quarter turn per sweep, held in the dwells."""
    phi = {0: 0.5 * np.pi * u, 1: np.full_like(u, 0.5 * np.pi), 2: 0.5 * np.pi * (1.0 + u),
           3: np.full_like(u, np.pi), 4: 0.5 * np.pi * (2.0 + u),
           5: np.full_like(u, 1.5 * np.pi), 6: 0.5 * np.pi * (3.0 + u),
           7: np.full_like(u, 2.0 * np.pi)}[k]
    return A * (1.0 - np.cos(phi))


#: the shapes that also move the tip along the seam: x (m) on piece k at u of a sweep length a
ALONG: dict[str, Callable[[int, np.ndarray, float, float], np.ndarray]] = {
    "triangle": _along_triangle,
    "circle": _along_circle,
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
        return self.offsets(s)[1]

    def band_lengths(self, band: float) -> tuple[float, float]:
        """Arc lengths (m) of one sweep within ``band`` (m) across the groove of its edge and
        of the centre line: what a dwell measured as "within the band" takes in besides the
        dwell (twice each, entering and leaving; long for the flat edges of sine and circle)."""
        f = SHAPES[self.shape]
        u = np.linspace(0.0, 1.0, 200001)
        y = f(u)   # increasing from 0 to 1
        r = min(band / self.amplitude, 1.0)
        u_edge = float(np.interp(1.0 - r, y, u))
        u_centre = float(np.interp(r, y, u))
        return self.sweep * (1.0 - u_edge), self.sweep * u_centre

    def offsets(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) (m): the tip's offset along the seam (+ ahead; 0 but for ``ALONG`` shapes)
        and across it (+ left) at arc lengths s (m) from the weave's start."""
        f = SHAPES[self.shape]
        along = ALONG.get(self.shape)
        a = self.sweep
        x = np.mod(np.asarray(s, dtype=float), self.wavelength)
        # breakpoints of one period and the offset (in units of A) on each piece
        b = np.cumsum([0.0, a, self.right, a, self.centre, a, self.left, a, self.centre])
        y = np.zeros_like(x)
        xa = np.zeros_like(x)
        pieces = (lambda u: -f(u), lambda u: -np.ones_like(u), lambda u: -f(1.0 - u),
                  lambda u: np.zeros_like(u), lambda u: f(u), lambda u: np.ones_like(u),
                  lambda u: f(1.0 - u), lambda u: np.zeros_like(u))
        for k, piece in enumerate(pieces):
            m = (x >= b[k]) & (x < b[k + 1])
            if np.any(m):
                u = (x[m] - b[k]) / max(b[k + 1] - b[k], 1e-300)
                y[m] = piece(u)
                if along is not None:
                    xa[m] = along(k, u, a, self.amplitude)
        return xa, self.amplitude * y


def lateral_in_seam_frame(T_S_T1: np.ndarray) -> np.ndarray:
    """The weave's unit direction (3,) in the seam frame (or (N, 3) for frames (N, 4, 4)):
    across the groove, perpendicular to the travel direction x_S and to the torch axis (the
    torch's z), towards +y_S when the torch stands along -z_S (the plane the work angle leaves
    free)."""
    a = np.asarray(T_S_T1)[..., :3, 2]
    lat = np.cross(np.array([1.0, 0.0, 0.0]), a)
    lat = np.where(lat[..., 1:2] < 0, -lat, lat)
    return lat / np.linalg.norm(lat, axis=-1, keepdims=True)
