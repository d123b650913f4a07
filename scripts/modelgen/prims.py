"""Solid primitives of a link and their mass properties, in the link frame (metres, kg)."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Prim:
    """A solid primitive of a link, in the link frame, metres.

    Cylinders and capsules are given by their axis end points ``a``, ``b`` and ``radius``; boxes
    by ``a`` = centre and ``half`` = half sizes (axis-aligned with the link frame). ``name``
    None leaves the geom unnamed; ``material`` names a material of the model.
    """

    name: str | None
    kind: str  # "cylinder" | "capsule" | "box"
    a: Vec3
    b: Vec3 = (0.0, 0.0, 0.0)
    radius: float = 0.0
    half: Vec3 = (0.0, 0.0, 0.0)
    material: str = "body"

    def volume(self) -> float:
        """Volume, m^3."""
        if self.kind == "box":
            return 8.0 * float(np.prod(self.half))
        L = float(np.linalg.norm(np.subtract(self.b, self.a)))
        v = np.pi * self.radius**2 * L
        if self.kind == "capsule":
            v += 4.0 / 3.0 * np.pi * self.radius**3
        return v

    def inertia(self, mass: float) -> tuple[np.ndarray, np.ndarray]:
        """(centre (3,), inertia about the centre in the link frame (3, 3)) for a uniform solid."""
        if self.kind == "box":
            h2 = np.square(self.half)
            return np.array(self.a), mass / 3.0 * np.diag([h2[1] + h2[2], h2[0] + h2[2],
                                                           h2[0] + h2[1]])
        a, b = np.array(self.a), np.array(self.b)
        L = float(np.linalg.norm(b - a))
        r = self.radius  # capsules approximated by their cylinder (their caps are small)
        local = mass * np.diag([(3 * r**2 + L**2) / 12, (3 * r**2 + L**2) / 12, r**2 / 2])
        z = (b - a) / L
        x = np.cross(z, [1.0, 0.0, 0.0])
        if np.linalg.norm(x) < 1e-9:
            x = np.cross(z, [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        return (a + b) / 2, R @ local @ R.T


def cyl(name: str | None, a: Sequence[float], b: Sequence[float], r: float,
        material: str = "body") -> Prim:
    """A cylinder from ``a`` to ``b`` of radius ``r``."""
    return Prim(name, "cylinder", tuple(map(float, a)), tuple(map(float, b)), radius=r,
                material=material)


def box(name: str | None, centre: Sequence[float], half: Sequence[float],
        material: str = "body") -> Prim:
    """An axis-aligned box about ``centre`` with half sizes ``half``."""
    return Prim(name, "box", tuple(centre), half=tuple(half), material=material)


def composite_inertia(prims: Sequence[Prim], mass: float) -> tuple[np.ndarray, np.ndarray]:
    """(centre of mass (3,), inertia about it (3, 3)) of a uniform-density link made of
    ``prims`` with total ``mass`` (kg), in the link frame."""
    vols = np.array([p.volume() for p in prims])
    masses = mass * vols / vols.sum()
    parts = [p.inertia(m) for p, m in zip(prims, masses)]
    com = sum(m * c for m, (c, _) in zip(masses, parts)) / mass
    inertia = np.zeros((3, 3))
    for m, (c, Ic) in zip(masses, parts):
        d = c - com
        inertia += Ic + m * (d @ d * np.eye(3) - np.outer(d, d))
    return com, inertia


#: visual-only pull-back (m) of a box face that lies flush with a cylinder end cap of its link
#: (same plane, same outward normal, a common area): two coincident drawn surfaces z-fight, i.e.
#: the depth test orders them at random per pixel and the render shows a flickering speckle of
#: both colours (the turret box of link1 is as wide as its joint-2 motor drum). The box face
#: moves back into the box, so the cap is drawn whole; 1 mm is invisible at the cameras'
#: distances and ~30 depth steps. Collision geoms (hence masses, inertias, clearances) keep the
#: flush faces.
VISUAL_INSET = 0.001


def _flush_cap_sides(box_prim: Prim, c: Prim) -> list[tuple[int, float]]:
    """(axis k, side +-1) of each face of ``box_prim`` flush with an end cap of cylinder ``c``
    whose disc overlaps the face over an area (the cylinder's axis along a link-frame axis)."""
    a, b = np.array(c.a, dtype=float), np.array(c.b, dtype=float)
    d = b - a
    k = int(np.argmax(np.abs(d)))
    if np.abs(np.delete(d, k)).max() > 1e-12:
        return []  # a tilted cylinder: its caps are not parallel to a box face
    centre, half = np.array(box_prim.a, dtype=float), np.array(box_prim.half, dtype=float)
    i, j = (x for x in range(3) if x != k)
    dist = np.hypot(max(abs(a[i] - centre[i]) - half[i], 0.0),
                    max(abs(a[j] - centre[j]) - half[j], 0.0))
    if dist >= c.radius - 1e-9:
        return []  # the disc misses the face (or touches it along an edge)
    out = []
    for end, side in ((b, np.sign(d[k])), (a, -np.sign(d[k]))):
        if abs(end[k] - (centre[k] + side * half[k])) < 1e-9:
            out.append((k, float(side)))
    return out


def visual_prims(prims: Sequence[Prim]) -> list[Prim]:
    """The visual twins of one link's collision ``prims``: equal, but every box face flush with
    a cylinder end cap of the link is pulled back by VISUAL_INSET (see there)."""
    out = []
    for p in prims:
        if p.kind == "box":
            sides = {s for c in prims if c.kind == "cylinder" for s in _flush_cap_sides(p, c)}
            centre, half = np.array(p.a, dtype=float), np.array(p.half, dtype=float)
            for k, side in sorted(sides):
                half[k] -= VISUAL_INSET / 2
                centre[k] -= side * VISUAL_INSET / 2
            p = replace(p, a=tuple(centre), half=tuple(half))
        out.append(p)
    return out
