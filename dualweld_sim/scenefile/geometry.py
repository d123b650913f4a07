"""The mesh ``[workpiece]`` and geometry ``[seam]`` tables, the same in every cell kind.

Reading only: the files named are checked to exist and the numbers are validated into a
:class:`~dualweld_sim.seams.from_scene.MeshPartsSpec` and a
:class:`~dualweld_sim.seams.from_scene.SeamSpec` (SI). Loading the meshes and building the seam
is resolving, which the cell does (:func:`resolve_mesh_parts`, :func:`resolve_geometry_seam`),
refusing geometry that gives no seam with the key most likely to fix it.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..seams.from_scene import GEOMETRY_SEAM_TYPES, MeshPartsSpec, SceneSeam, SeamSpec
from .reader import ANGLE_DEG, MAX_SIZE_MM, MIN_SIZE_MM, POS_MM, SceneReader, pose_mm_deg, show

MAX_PARTS = 16
MAX_PIECES = 12
#: keys of a mesh [workpiece] in every cell (a cell may add its own, e.g. the grip)
MESH_WORKPIECE_KEYS = {"type", "parts", "scale", "part_xyz_mm", "part_rpy_deg", "wall_mm"}
_PIECE_KEYS = {"type", "pieces", "start_near_mm", "reverse"}
#: keys of each geometry [seam] type
GEOMETRY_SEAM_KEYS: dict[str, set[str]] = {
    "saddle": _PIECE_KEYS | {"main_radius_mm", "branch_radius_mm", "branch_offset_mm",
                             "branch_angle_deg", "start_deg"},
    "mesh_intersection": _PIECE_KEYS | {"parts", "near_mm", "smoothing_mm",
                                        "normal_smoothing_deg"},
    "polyline": _PIECE_KEYS | {"csv", "smoothing_mm", "normal_smoothing_deg", "closed"},
    "mesh_edge": _PIECE_KEYS | {"part", "sharp_angle_deg", "corner_angle_deg", "loop",
                                "near_mm", "smoothing_mm", "normal_smoothing_deg"},
}
assert set(GEOMETRY_SEAM_KEYS) == set(GEOMETRY_SEAM_TYPES)


@dataclass(frozen=True)
class GeometrySeamRead:
    """A geometry [seam] table as read: the spec (SI) and the key to name when its geometry
    gives no seam."""

    spec: SeamSpec
    failure_key: str


def mesh_files(r: SceneReader, table: str, d: dict[str, Any], key: str) -> tuple[Path, ...]:
    """A non-empty list of mesh files (STL, OBJ, PLY) named relative to the scene's folder."""
    from ..sim.mesh_workpiece import SUPPORTED_SUFFIXES

    v = d.get(key)
    if v is None:
        raise r.fail(table, f"missing key {show(key)}: the part mesh files, e.g. parts = "
                     '["part.stl"] (relative to the scene file)')
    if not isinstance(v, list) or not v or len(v) > MAX_PARTS or \
            any(not isinstance(x, str) for x in v):
        raise r.fail(table, f"{key} must be a list of 1 to {MAX_PARTS} file names, got "
                     f"{show(v)}", key)
    out = []
    for i, name in enumerate(v):
        f = r.file(table, {key: name}, key)
        if f.suffix.lower() not in SUPPORTED_SUFFIXES:
            raise r.fail(table, f"{key}[{i}] {show(name)}: unsupported mesh format (use "
                         f"{', '.join(SUPPORTED_SUFFIXES)})", key)
        out.append(f)
    if len(set(out)) != len(out):
        raise r.fail(table, f"{key} names the same file twice: {show(v)}", key)
    return tuple(out)

def read_mesh_parts(r: SceneReader, wp: dict[str, Any], grip_diameter: float | None = None
                    ) -> MeshPartsSpec:
    """The mesh [workpiece]: files, scale, part frame (in the cell's work frame), wall (m, None:
    solid parts); not loaded yet (:func:`resolve_mesh_parts`)."""
    files = mesh_files(r, "workpiece", wp, "parts")
    scale = r.number("workpiece", wp, "scale", 1.0, positive=True, hi=1000.0)
    T = pose_mm_deg(r.vector("workpiece", wp, "part_xyz_mm", 3, [0, 0, 0], *POS_MM),
                    r.vector("workpiece", wp, "part_rpy_deg", 3, [0, 0, 0], *ANGLE_DEG))
    wall = None
    if "wall_mm" in wp:
        wall = r.number("workpiece", wp, "wall_mm", None, 0.1, MAX_SIZE_MM) * 1e-3
    return MeshPartsSpec(parts=files, scale=scale, T_u_part=T, grip_diameter=grip_diameter,
                         wall=wall)


def resolve_mesh_parts(r: SceneReader, spec: MeshPartsSpec) -> MeshPartsSpec:
    """Load the parts (trimesh, metres, placed); a part that is not a closed solid needs
    wall_mm for its mass."""
    from ..seams.from_scene import load_parts

    try:
        meshes = tuple(load_parts(spec))
    except InputError as exc:
        raise r.fail("workpiece", f"parts: {exc}", "parts") from None
    for f, m in zip(spec.parts, meshes):
        if spec.wall is None and not (m.is_watertight and m.volume > 0):
            raise r.fail("workpiece", f"parts: {f.name} is not a closed (watertight) solid, so "
                         "it has no solid mass: give wall_mm (a sheet of that thickness)", "parts")
    return dataclasses.replace(spec, meshes=meshes)


def read_geometry_seam(r: SceneReader, se: dict[str, Any], kind: str, n: int
                       ) -> GeometrySeamRead:
    """Read a geometry seam's keys (SI) of a workpiece of ``n`` parts; parts are numbered from 0
    in every cell. A saddle starts at ``start_deg`` (theta round the branch from the +x crown)
    or at its point nearest ``start_near_mm`` (part frame), not both."""
    pos = POS_MM
    prm: dict[str, Any] = {}
    key_of_failure = "type"
    if kind == "saddle":
        size = (MIN_SIZE_MM, MAX_SIZE_MM)
        prm["main_radius"] = r.number("seam", se, "main_radius_mm", None, *size) * 1e-3
        prm["branch_radius"] = r.number("seam", se, "branch_radius_mm", None, *size) * 1e-3
        prm["branch_offset"] = r.number("seam", se, "branch_offset_mm", 0.0,
                                        -MAX_SIZE_MM, MAX_SIZE_MM) * 1e-3
        b = r.number("seam", se, "branch_angle_deg", 90.0, 1.0, 179.0)
        prm["branch_angle"] = float(np.deg2rad(b))
        if "start_deg" in se:
            if "start_near_mm" in se:
                raise r.fail("seam", "give either start_deg or start_near_mm for the saddle's "
                             "start, not both", "start_deg")
            prm["start_angle"] = float(np.deg2rad(r.number("seam", se, "start_deg", None,
                                                           *ANGLE_DEG)))
        if abs(prm["branch_offset"]) + prm["branch_radius"] >= prm["main_radius"]:
            raise r.fail("seam", f"|branch_offset_mm| + branch_radius_mm = "
                         f"{(abs(prm['branch_offset']) + prm['branch_radius']) * 1e3:g} must be "
                         f"less than main_radius_mm = {prm['main_radius'] * 1e3:g} (the branch "
                         "must sit on the main pipe)", "branch_radius_mm")
    elif kind == "mesh_intersection":
        if n < 2:
            raise r.fail("seam", "mesh_intersection needs two workpiece parts, [workpiece] parts "
                         f"has {n}", "type")
        ij = se.get("parts", [0, 1])
        if not isinstance(ij, list) or len(ij) != 2 or any(
                isinstance(x, bool) or not isinstance(x, int) or not 0 <= x < n for x in ij) \
                or ij[0] == ij[1]:
            raise r.fail("seam", f"parts must be two different indices into [workpiece] parts "
                         f"(0..{n - 1}), got {show(ij)}", "parts")
        prm["parts"] = (int(ij[0]), int(ij[1]))
        if "near_mm" in se:
            prm["near"] = r.vector("seam", se, "near_mm", 3, None, *pos) * 1e-3
        key_of_failure = "parts"
    elif kind == "polyline":
        prm["csv"] = r.file("seam", se, "csv")
        prm["closed"] = r.boolean("seam", se, "closed", False)
        key_of_failure = "csv"
    else:  # mesh_edge
        prm["part"] = r.integer("seam", se, "part", 0, 0, n - 1)
        prm["sharp_angle_deg"] = r.number("seam", se, "sharp_angle_deg", 30.0, 1.0, 179.0)
        prm["corner_angle_deg"] = r.number("seam", se, "corner_angle_deg", 45.0, 1.0, 179.0)
        if "loop" in se and "near_mm" in se:
            raise r.fail("seam", "give either loop or near_mm to pick the edge loop, not both",
                         "loop")
        if "near_mm" in se:
            prm["near"] = r.vector("seam", se, "near_mm", 3, None, *pos) * 1e-3
            key_of_failure = "near_mm"
        else:
            prm["loop"] = r.integer("seam", se, "loop", 0, 0, 10_000)
            key_of_failure = "loop"
    if kind != "saddle":
        # the spline through the points: 0 interpolates (exact data), > 0 is the points' noise
        # per coordinate (mm) and their normals' (deg): a penalised smoothing spline
        prm["smoothing"] = r.number("seam", se, "smoothing_mm", 0.0, 0.0, 100.0) * 1e-3
        prm["normal_smoothing"] = float(np.deg2rad(r.number("seam", se, "normal_smoothing_deg",
                                                            0.0, 0.0, 45.0)))
    pieces = r.integer("seam", se, "pieces", 1, 1, MAX_PIECES)
    start = None
    if "start_near_mm" in se:
        start = r.vector("seam", se, "start_near_mm", 3, None, *pos) * 1e-3
    spec = SeamSpec(type=kind, params=prm, pieces=pieces, start_near=start,
                    reverse=r.boolean("seam", se, "reverse", False), name=kind)
    return GeometrySeamRead(spec, key_of_failure)


def resolve_geometry_seam(r: SceneReader, read: GeometrySeamRead, parts: MeshPartsSpec
                          ) -> SceneSeam:
    """Build the seam from the loaded parts (seams/from_scene.py); geometry that gives no seam
    is refused naming the key most likely to fix it, and so is a saddle off its meshes
    (:func:`check_saddle_on_parts`)."""
    from ..seams.from_scene import build_seam

    if read.spec.type == "saddle":
        check_saddle_on_parts(r, read.spec.params, parts)
    try:
        return build_seam(read.spec, parts, list(parts.meshes))
    except InputError as exc:
        msg = str(exc)
        key = "start_near_mm" if "start_near_mm" in msg else read.failure_key
        raise r.fail("seam", f"{read.spec.type}: {msg}", key) from None


#: how far (m) the analytic saddle may lie from the part meshes' surfaces: the chord sag of a
#: tessellated pipe (0.05 mm for 150 mm on 128 sides) and the modelling tolerance, far below
#: the torch standoff a wrong radius costs
SADDLE_ON_MESH_TOL = 1.0e-3


def _circle_fit(uv: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (2,) and radius of the circle through points (K, 2) (algebraic least squares,
    u^2 + v^2 + D u + E v + F = 0; the radius the median distance from that centre)."""
    A = np.c_[uv, np.ones(len(uv))]
    sol, *_ = np.linalg.lstsq(A, -(uv ** 2).sum(axis=1), rcond=None)
    centre = -0.5 * sol[:2]
    return centre, float(np.median(np.linalg.norm(uv - centre, axis=1)))


def check_saddle_on_parts(r: SceneReader, prm: dict[str, Any], parts: MeshPartsSpec,
                          samples: int = 180) -> None:
    """Refuse a saddle ([seam] main/branch radius, offset, angle) that does not lie on the
    surfaces of the workpiece's first two parts, the main pipe and the branch, as the helix
    must lie on its tube: ``samples`` seam points against each mesh surface (trimesh's
    nearest point). The message says which dimension disagrees: the radius each mesh
    measures (a circle fitted to its vertices across the saddle's main or branch axis; the
    branch's centre also measures the branch offset), or, when they agree, the branch angle or
    the placement. No check with fewer than two parts."""
    from ..seams.saddle import SaddleSeam

    meshes = list(parts.meshes)
    if len(meshes) < 2:
        return
    T = np.asarray(parts.T_u_part, dtype=float)
    seam = SaddleSeam(prm["main_radius"], prm["branch_radius"],
                      branch_axis_offset=prm.get("branch_offset", 0.0),
                      branch_angle=prm.get("branch_angle", np.pi / 2), pose=T)
    th = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
    p_u = seam.point(th)
    b = seam.branch_angle
    e = branch_offset = seam.branch_axis_offset
    worst = []
    for k, (name, key, true_r) in enumerate((("main", "main_radius_mm", seam.main_radius),
                                             ("branch", "branch_radius_mm",
                                              seam.branch_radius))):
        _, dist, _ = meshes[k].nearest.on_surface(p_u)
        q = (np.asarray(meshes[k].vertices) - T[:3, 3]) @ T[:3, :3]  # in the part (tee) frame
        if k == 0:  # the main pipe: a circle across the part frame's x axis
            centre, radius = _circle_fit(q[:, 1:3])
        else:       # the branch: a circle across its axis (cos b, 0, sin b)
            centre, radius = _circle_fit(np.c_[q @ np.array([np.sin(b), 0.0, -np.cos(b)]),
                                               q[:, 1]])
            branch_offset = float(centre[1])
        worst.append((float(dist.max()), name, key, true_r, radius, k))
    off = [w for w in worst if w[0] > SADDLE_ON_MESH_TOL]
    if not off:
        return
    files = [f.name for f in parts.parts]
    dist, name, key, _, _, k = max(off)
    if abs(branch_offset - e) > SADDLE_ON_MESH_TOL:
        raise r.fail("seam", f"saddle branch_offset_mm = {e * 1e3:g} disagrees with the branch "
                     f"mesh ([workpiece] parts[1], {files[1]}), whose axis measures "
                     f"{round(branch_offset * 1e3, 1) + 0.0:.1f} mm off the main pipe's: the seam lies up to "
                     f"{dist * 1e3:.1f} mm off the {name} mesh; set "
                     f"branch_offset_mm = {round(branch_offset * 1e3, 1) + 0.0:.1f}", "branch_offset_mm")
    bad_r = [w for w in off if abs(w[4] - w[3]) > SADDLE_ON_MESH_TOL]
    if bad_r:
        dist, name, key, true_r, radius, k = max(bad_r, key=lambda w: abs(w[4] - w[3]))
        raise r.fail("seam", f"saddle {key} = {true_r * 1e3:g} disagrees with the {name} "
                     f"mesh ([workpiece] parts[{k}], {files[k]}), whose radius "
                     f"measures {radius * 1e3:.1f} mm: the seam lies up to {dist * 1e3:.1f} mm "
                     "off its surface (the torch would run into the part); set "
                     f"{key} = {radius * 1e3:.1f} or use the matching mesh", key)
    raise r.fail("seam", f"the saddle lies up to {dist * 1e3:.1f} mm off the {name} mesh "
                 f"([workpiece] parts[{k}], {files[k]}) although both radii and the branch "
                 "offset match it: the branch's angle disagrees (branch_angle_deg) or the "
                 "meshes are placed otherwise (part_xyz_mm, part_rpy_deg)", "branch_angle_deg")
