"""Seams from a scene's geometry: the [seam] table of a mesh workpiece -> the seam in work_frame,
split into the pieces the cell welds one after another.

The scene loader (``dualweld_sim/scene.py``) only reads and checks keys into a :class:`SeamSpec`
(and the workpiece into a :class:`MeshPartsSpec`); this module builds the geometry:

- ``saddle``: :class:`~dualweld_sim.seams.saddle.SaddleSeam` (analytic), placed with the part
  frame's pose in u;
- ``mesh_intersection``: the intersection curve of two workpiece parts
  (:func:`~dualweld_sim.seams.saddle.intersection_from_meshes`);
- ``polyline``: a measured point CSV (:meth:`PolylineSeam.from_points`), points (mm) and optional
  normals in the part frame;
- ``mesh_edge``: a sharp-edge chain of one part (:func:`~dualweld_sim.seams.mesh_edges.edge_loops`),
  picked by index (longest first) or as the chain passing nearest a point.

Every point given in a scene (``near_mm``, ``start_near_mm``) is in the part frame, like the meshes
and the CSV. The whole seam (:class:`SceneSeam`) is split into ``pieces`` pieces of equal arc
length (:class:`SeamPiece`); each implements the Seam protocol of ``seams/base.py`` and
``SceneSeam.arc(k)`` = ``piece(k)`` (k from 1) is what the two-robot planner welds, one piece after
the other with the return move between them. A closed seam's pieces join end to start and the
last one ends where the first began.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import InputError
from .base import Seam

#: seam types built here (mitre_oval, the bent pipe's, lives in cells/zhang2012/planner/)
GEOMETRY_SEAM_TYPES = ("saddle", "mesh_intersection", "polyline", "mesh_edge")
#: dense samples per seam for the arc-length tables used to split it
_DENSE = 20001


@dataclass(frozen=True, eq=False)
class MeshPartsSpec:
    """A workpiece made of mesh files: paths, metres per file unit, the part frame in u (4, 4),
    the gripped section's diameter (m, None: measured from the meshes at the grip) and the wall
    thickness used for the mass (m, None: the parts are solid)."""

    parts: tuple[Path, ...]
    scale: float = 1.0
    T_u_part: np.ndarray = field(default_factory=lambda: np.eye(4))
    grip_diameter: float | None = None
    wall: float | None = None
    #: the parts loaded in u (trimesh, metres), when the scene loader has read them
    meshes: tuple = field(default=(), repr=False)


@dataclass(frozen=True, eq=False)
class SeamSpec:
    """A [seam] table of a geometry seam type, SI units: ``params`` per type (see the module
    notes), the number of equal pieces, the loop's start (a point in the part frame, m) and
    whether to run the seam the other way."""

    type: str
    params: dict[str, Any]
    pieces: int = 1
    start_near: np.ndarray | None = None
    reverse: bool = False
    name: str = "seam"


def load_parts(wp: MeshPartsSpec):
    """The workpiece's meshes (trimesh) in u (metres), one per file."""
    from ..sim.mesh_workpiece import load_workpiece

    return [load_workpiece(p, scale=wp.scale, T_place=wp.T_u_part) for p in wp.parts]


# ------------------------------------------------------------------------------ pieces
class SeamPiece:
    """The stretch of ``base`` from parameter ``u_start`` to ``u_end`` (u_end < u_start runs it
    backwards), re-parametrised u in [0, 1]; closed bases wrap their parameter."""

    def __init__(self, base: Seam, u_start: float, u_end: float, name: str):
        self.base = base
        self.u_start = float(u_start)
        self.u_end = float(u_end)
        self.name = name
        self.u_range = (0.0, 1.0)

    def _u(self, u: np.ndarray) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        return self.u_start + u * (self.u_end - self.u_start)

    def point(self, u: np.ndarray) -> np.ndarray:
        return self.base.point(self._u(u))

    def normal(self, u: np.ndarray) -> np.ndarray:
        return self.base.normal(self._u(u))


class SceneSeam(SeamPiece):
    """The scene's whole seam in work_frame (Seam protocol: the loop from its start, once round
    in the welding direction) and its pieces (``pieces``, ``piece(k)``, ``arc(k)``, k from 1).
    It is the piece of ``base`` from the first bound to the last (point/normal of SeamPiece)."""

    def __init__(self, base: Seam, closed: bool, name: str, pieces: int,
                 start: float | None = None, reverse: bool = False, kind: str = ""):
        if pieces < 1:
            raise InputError(f"seam {name!r}: pieces must be >= 1, got {pieces}")
        self.base = base
        self.closed = bool(closed)
        self.name = name
        self.kind = kind
        u0, u1 = (float(v) for v in base.u_range)
        period = u1 - u0
        u = np.linspace(u0, u1, _DENSE)
        p = np.asarray(base.point(u), dtype=float)
        # arc length in u: a spline of the points (error ~ h^4), as seams/base.resample_arclength
        pu = CubicSpline(u, p, axis=0)
        speed = np.linalg.norm(pu(u, 1), axis=1)
        s = np.r_[0.0, np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))]
        L = float(s[-1])
        if not L > 0:
            raise InputError(f"seam {name!r} has zero length")
        self.length = L
        u_of_s = CubicSpline(s, u)
        if start is None:
            s0 = 0.0
        else:
            if not self.closed:
                raise InputError(f"seam {name!r}: start_near_mm applies to closed seams only")
            s0 = float(s[int(np.argmin(np.linalg.norm(p - start, axis=1)))])
        ss = np.linspace(0.0, L, pieces + 1)
        if reverse:
            ss = -ss

        def u_at(x: float) -> float:
            """Parameter at arc length x from the start (wrapped for closed seams)."""
            x = s0 + x
            turns = math.floor(x / L) if self.closed else 0
            return float(u_of_s(min(max(x - turns * L, 0.0), L))) + turns * period

        if reverse and not self.closed:
            ss = ss + L
        bounds = [u_at(x) for x in ss]
        # the ends of a closed loop: exactly one period apart
        if self.closed:
            bounds[-1] = bounds[0] + (-period if reverse else period)
        self.u_start, self.u_end = bounds[0], bounds[-1]
        self.pieces: tuple[SeamPiece, ...] = tuple(
            SeamPiece(base, bounds[k], bounds[k + 1], f"{name}_piece{k + 1}")
            for k in range(pieces))
        self.u_range = (0.0, 1.0)

    def piece(self, k: int) -> SeamPiece:
        """Piece k (1 .. len(pieces)), in welding order."""
        if not 1 <= k <= len(self.pieces):
            raise ValueError(f"seam {self.name!r} has pieces 1..{len(self.pieces)}, not {k}")
        return self.pieces[k - 1]

    #: the planner welds ``arc(k)`` for k in the scene's weld.arcs (the pieces here)
    arc = piece

    def __len__(self) -> int:
        return len(self.pieces)


# ------------------------------------------------------------------------------ builders
def _placed(T: np.ndarray, x: np.ndarray | None) -> np.ndarray | None:
    return None if x is None else T[:3, :3] @ np.asarray(x, dtype=float) + T[:3, 3]


def build_seam(spec: SeamSpec, wp: MeshPartsSpec, meshes: list | None = None) -> SceneSeam:
    """The scene's seam in work_frame (u), split into ``spec.pieces`` pieces.

    ``meshes``: the workpiece's parts already loaded in u (:func:`load_parts`), else loaded here
    when the seam type needs them. InputError for geometry that gives no seam (meshes that do not
    cross, a loop index beyond the chains found, ...), naming the key to change.
    """
    T = np.asarray(wp.T_u_part, dtype=float)
    prm = spec.params
    kind = spec.type
    start = _placed(T, spec.start_near)
    if kind not in GEOMETRY_SEAM_TYPES:
        raise InputError(f"seam type {kind!r}: not a geometry seam "
                         f"({', '.join(GEOMETRY_SEAM_TYPES)})")
    if kind == "saddle":
        from .saddle import SaddleSeam

        base = SaddleSeam(prm["main_radius"], prm["branch_radius"],
                          branch_axis_offset=prm.get("branch_offset", 0.0),
                          branch_angle=prm.get("branch_angle", math.pi / 2), name=spec.name,
                          pose=T)
        closed = True
        if "start_angle" in prm:  # start_deg: the loop starts at this theta (its point, in u)
            start = base.point(np.array([prm["start_angle"]]))[0]
    elif kind == "polyline":
        from .polyline import PolylineSeam, read_points_csv

        P, N = read_points_csv(prm["csv"])
        if N is None:
            raise InputError(f"{Path(prm['csv']).name}: no nx,ny,nz columns; a polyline seam "
                             "needs the surface normals (groove bisector) at its points")
        P = P @ T[:3, :3].T + T[:3, 3]
        N = N @ T[:3, :3].T
        try:
            base = PolylineSeam.from_points(P, N, smoothing=prm.get("smoothing", 0.0),
                                            normal_smoothing=prm.get("normal_smoothing", 0.0),
                                            closed=prm.get("closed", False), name=spec.name)
        except InputError as exc:
            raise InputError(f"{Path(prm['csv']).name}: {exc}") from None
        closed = base.closed
    else:
        meshes = (list(wp.meshes) or load_parts(wp)) if meshes is None else meshes
        smooth = {"smoothing": prm.get("smoothing", 0.0),
                  "normal_smoothing": prm.get("normal_smoothing", 0.0)}
        if kind == "mesh_intersection":
            from .saddle import intersection_from_meshes

            i, j = prm["parts"]
            base = intersection_from_meshes(meshes[i], meshes[j], near=_placed(T, prm.get("near")),
                                            name=spec.name, **smooth)
        else:
            from .mesh_edges import edge_loops

            loops = edge_loops(meshes[prm["part"]],
                               sharp_angle_deg=prm.get("sharp_angle_deg", 30.0),
                               corner_angle_deg=prm.get("corner_angle_deg", 45.0), name=spec.name,
                               **smooth)
            if not loops:
                raise InputError(f"seam {spec.name!r}: part {prm['part']} has no edges sharper "
                                 f"than {prm.get('sharp_angle_deg', 30.0):g} deg")
            near = _placed(T, prm.get("near"))
            if near is not None:
                base = min(loops, key=lambda c: float(np.min(np.linalg.norm(
                    c.data_points - near, axis=1))))
            else:
                k = prm.get("loop", 0)
                if k >= len(loops):
                    raise InputError(f"seam {spec.name!r}: loop {k} asked, but part "
                                     f"{prm['part']} has {len(loops)} edge chains (0.."
                                     f"{len(loops) - 1}, longest first)")
                base = loops[k]
        closed = base.closed
    return SceneSeam(base, closed, spec.name, spec.pieces, start=start,
                     reverse=spec.reverse, kind=kind)

