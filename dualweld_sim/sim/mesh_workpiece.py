"""Workpieces from mesh files: load an STL / OBJ / PLY part and add it to a MuJoCo ``MjSpec`` body.

``load_workpiece(path, scale, T_place)`` reads the file with trimesh, scales it into metres
(``scale`` = metres per file unit: 0.001 for a millimetre STL), places it with the rigid transform
``T_place`` (the part's frame in the frame of the body it will hang on, e.g. work_frame), merges
duplicate vertices, drops degenerate faces and, for a closed mesh, winds it outwards.

``add_mesh_workpiece(spec, body, mesh, name)`` adds to ``body``:

- one visual geom ``{name}_visual`` (group 2, no contacts, massless) of the full mesh;
- collision geoms ``{name}/hull<k>`` (group 3, contype / conaffinity 1), each a convex mesh,
  because MuJoCo collides a mesh geom as its convex hull. The pieces (``convex_pieces``):
  ``method="auto"`` splits the mesh into connected components; a component that is convex
  (its hull's volume within ``convex_tolerance`` of its own) is its own hull; a concave closed
  component goes through V-HACD (``trimesh.decomposition.convex_decomposition``, the ``vhacdx``
  wheel that trimesh[easy] -- a dependency of yourdfpy -- installs; no system libraries) when
  that is importable. Otherwise, and for open (non-watertight) components, the fallback is the
  component's convex hull, logged as a warning because it fills concave corners (a fillet corner
  would then collide with the torch). ``"vhacd"``, ``"components"`` and ``"hull"`` (one hull of
  everything) force a method.

Mass: by default the collision geoms carry ``density`` (kg/m^3) and MuJoCo computes the body's
inertia from the hulls (V-HACD's hulls overlap and cover the part, so it overestimates a little).
``explicit_inertia=True`` instead sets the body's inertial from the watertight mesh itself
(trimesh mass properties, exact for a closed mesh) and makes every geom massless -- this replaces
whatever else the body would have contributed, so use it for a body holding just this part.

MuJoCo 4's ``MjsBody`` has no handle on its ``MjSpec``, and meshes are spec assets, so the spec is
passed too.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import trimesh

from ..errors import InputError
from ..transforms import checked_rigid

log = logging.getLogger(__name__)

SUPPORTED_SUFFIXES = (".stl", ".obj", ".ply")
STEEL_DENSITY = 7850.0   # kg/m^3
MAX_MESH_BYTES = 200_000_000
#: more connected components than this (a triangle soup) get one hull of everything: a hull per
#: component would cost one qhull call each (80k single-triangle components: minutes)
MAX_COMPONENTS = 256


def load_workpiece(path: str | Path, scale: float | tuple[float, float, float] = 1.0,
                   T_place: np.ndarray | None = None, *, fix_normals: bool = True
                   ) -> trimesh.Trimesh:
    """Read an STL / OBJ / PLY mesh, scale it (metres per file unit) and place it (T_place)."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: mesh file not found")
    if path.is_dir():
        raise InputError(f"{path}: is a directory, expected a mesh file")
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise InputError(f"{path}: unsupported mesh format {path.suffix!r} (use "
                         f"{', '.join(SUPPORTED_SUFFIXES)})")
    if path.stat().st_size > MAX_MESH_BYTES:
        raise InputError(f"{path}: {path.stat().st_size} bytes is too large for a workpiece "
                         f"mesh (at most {MAX_MESH_BYTES})")
    s = np.broadcast_to(np.asarray(scale, dtype=float), (3,)).copy() \
        if np.ndim(scale) in (0, 1) and np.size(scale) in (1, 3) else None
    if s is None or not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise InputError(f"{path}: scale must be a positive number or three positive numbers "
                         f"(metres per file unit), got {scale!r}")
    T = np.eye(4) if T_place is None else checked_rigid("T_place", T_place)
    try:
        # unprocessed first: trimesh's processing drops the faces of non-finite vertices
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # noqa: BLE001  (trimesh raises many kinds on bad files)
        raise InputError(f"{path}: cannot read the mesh ({type(exc).__name__}: {exc})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError(f"{path}: no triangles in the file")
    _refuse_non_finite(path, mesh)
    _refuse_bad_faces(path, mesh)
    mesh.process()
    S = np.diag(np.r_[s, 1.0])
    mesh.apply_transform(T @ S)
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise InputError(f"{path}: every triangle is degenerate")
    if fix_normals:
        trimesh.repair.fix_normals(mesh)
    mesh.metadata["source"] = str(path)
    mesh.metadata["scale"] = s.tolist()
    ext = float(np.max(mesh.extents))
    if not 1e-3 <= ext <= 20.0:
        log.warning("%s: the part is %.4g m across after scaling; is scale (%s) right?", path, ext,
                    s.tolist())
    return mesh


def vhacd_available() -> bool:
    """Whether trimesh's V-HACD convex decomposition (the ``vhacdx`` wheel) can be used."""
    try:
        import vhacdx  # noqa: F401
    except ImportError:
        return False
    return True


def _hull(m: trimesh.Trimesh) -> trimesh.Trimesh | None:
    try:
        h = m.convex_hull
    except Exception:  # noqa: BLE001  (qhull on flat or tiny input)
        return None
    if len(h.faces) < 4 or h.volume <= 1e-12:
        return None
    return h


def convex_pieces(mesh: trimesh.Trimesh, method: str = "auto", *, max_hulls: int = 16,
                  vhacd_resolution: int = 100_000, convex_tolerance: float = 0.01
                  ) -> tuple[list[trimesh.Trimesh], str]:
    """Convex pieces covering ``mesh`` for collision, and the method actually used."""
    if method not in ("auto", "vhacd", "components", "hull"):
        raise InputError(f"collision method {method!r}: use auto, vhacd, components or hull")
    if method == "hull":
        h = _hull(mesh)
        if h is None:
            raise InputError("the mesh has no volume: no convex hull for collision")
        return [h], "hull"
    if method == "vhacd":
        if not vhacd_available():
            raise InputError("collision method vhacd needs the vhacdx package "
                             "(pip install vhacdx, or trimesh[easy])")
        return _vhacd(mesh, max_hulls, vhacd_resolution), "vhacd"
    pieces: list[trimesh.Trimesh] = []
    used = set()
    n_comp = int(mesh.body_count)     # labels only: splitting 80k components costs minutes
    if n_comp > MAX_COMPONENTS:
        h = _hull(mesh)
        if h is None:
            raise InputError("the mesh has no volume: no convex hull for collision")
        log.warning("the mesh has %d connected components (more than %d): one convex hull of "
                    "all of them is used for collision", n_comp, MAX_COMPONENTS)
        return [h], "hull"
    comps = mesh.split(only_watertight=False)
    skipped = 0
    for comp in comps:
        h = _hull(comp)
        if h is None:
            skipped += 1
            continue
        if method == "components":
            pieces.append(h)
            used.add("components")
            continue
        closed = comp.is_watertight and comp.volume > 0
        if closed and h.volume <= comp.volume * (1.0 + convex_tolerance):
            pieces.append(h)
            used.add("components")
        elif closed and vhacd_available():
            pieces.extend(_vhacd(comp, max_hulls, vhacd_resolution))
            used.add("vhacd")
        else:
            why = "is open (not watertight)" if not closed else "is concave and vhacdx is missing"
            fill = (h.volume / comp.volume - 1.0) if closed else float("nan")
            log.warning("a mesh component %s: its convex hull is used for collision (it fills "
                        "concave corners%s)", why,
                        f"; {fill:.0%} more volume" if math.isfinite(fill) else "")
            pieces.append(h)
            used.add("components")
    if skipped:
        log.warning("%d flat or tiny mesh component(s) have no collision volume; skipped",
                    skipped)
    if not pieces:
        raise InputError("the mesh has no component with volume: nothing to collide with")
    return pieces, "+".join(sorted(used))


def _vhacd(mesh: trimesh.Trimesh, max_hulls: int, resolution: int) -> list[trimesh.Trimesh]:
    from trimesh.decomposition import convex_decomposition

    parts = convex_decomposition(mesh, maxConvexHulls=int(max_hulls), resolution=int(resolution))
    out = []
    for p in parts:
        h = _hull(trimesh.Trimesh(p["vertices"], p["faces"], process=True))
        if h is not None:
            out.append(h)
    if not out:
        raise InputError("V-HACD returned no convex pieces for the mesh")
    return out


def _refuse_non_finite(path: Path, mesh: trimesh.Trimesh) -> None:
    """InputError naming the first vertex (and a triangle using it) with a NaN or infinite
    coordinate, as the file gives them (before merging)."""
    V = np.asarray(mesh.vertices, dtype=float)
    bad = np.flatnonzero(~np.all(np.isfinite(V), axis=1))
    if len(bad) == 0:
        return
    k = int(bad[0])
    F = np.asarray(mesh.faces)
    tri = np.flatnonzero(np.any(F == k, axis=1))
    where = f", used by triangle {int(tri[0])}" if len(tri) else ""
    n = f"{len(bad)} vertex has" if len(bad) == 1 else f"{len(bad)} vertices have"
    raise InputError(f"{path}: vertex {k} is {V[k].tolist()}{where} ({n} NaN or infinite "
                     "coordinates): every coordinate must be a finite number")


def _refuse_bad_faces(path: Path, mesh: trimesh.Trimesh) -> None:
    """InputError naming the first triangle whose vertex index is not a vertex of the file
    (an OBJ or PLY face pointing past the vertex list)."""
    F = np.asarray(mesh.faces)
    bad = np.flatnonzero(np.any((F < 0) | (F >= len(mesh.vertices)), axis=1))
    if len(bad):
        k = int(bad[0])
        raise InputError(f"{path}: triangle {k} uses vertex {F[k].tolist()}, but the file has "
                         f"{len(mesh.vertices)} vertices ({len(bad)} such triangles)")


@dataclass(frozen=True, eq=False)
class MeshWorkpiece:
    """What :func:`add_mesh_workpiece` added: geom and mesh names, the convex pieces (in the
    body frame), the decomposition used, and the part's volume (m^3) and mass (kg) when closed."""

    name: str
    visual_geom: str
    collision_geoms: tuple[str, ...]
    meshes: tuple[str, ...]
    pieces: tuple[trimesh.Trimesh, ...] = field(repr=False)
    method: str = ""
    volume: float | None = None
    mass: float | None = None


def add_mesh_workpiece(spec: mujoco.MjSpec, body: mujoco.MjsBody, mesh: trimesh.Trimesh,
                       name: str, *, collision: str = "auto",
                       rgba: tuple[float, float, float, float] = (0.62, 0.64, 0.68, 1.0),
                       material: str | None = None, density: float = STEEL_DENSITY,
                       explicit_inertia: bool = False, max_hulls: int = 16,
                       vhacd_resolution: int = 100_000, visual_group: int = 2,
                       collision_group: int = 3, contype: int = 1, conaffinity: int = 1
                       ) -> MeshWorkpiece:
    """Add ``mesh`` (vertices in ``body``'s frame, metres) to ``body`` of ``spec``: a visual
    geom and convex collision geoms (see the module notes). Returns the names added."""
    if not name or "/" in name:
        raise InputError(f"workpiece name {name!r} must be non-empty without '/'")
    if not (math.isfinite(density) and density > 0):
        raise InputError(f"density {density} kg/m^3 must be positive")
    V = np.asarray(mesh.vertices, dtype=float)
    F = np.asarray(mesh.faces, dtype=np.int64)
    if len(F) == 0 or not np.all(np.isfinite(V)):
        raise InputError(f"workpiece {name!r}: empty mesh or non-finite vertices")
    from ..report.atomic import interruptible

    # qhull and V-HACD are long C calls: run where SIGINT / SIGTERM still take effect
    pieces, method = interruptible(convex_pieces, mesh, collision, max_hulls=max_hulls,
                                   vhacd_resolution=vhacd_resolution)
    closed = bool(mesh.is_watertight and mesh.volume > 0)
    vis_mesh = spec.add_mesh(name=f"{name}_visual", uservert=V.ravel().tolist(),
                             userface=F.ravel().tolist())
    vis_mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL   # open meshes compile too
    if material is None:
        material = f"{name}/material"
        spec.add_material(name=material, rgba=list(rgba), specular=0.5, shininess=0.5)
    vis = body.add_geom(name=f"{name}_visual", type=mujoco.mjtGeom.mjGEOM_MESH,
                        meshname=f"{name}_visual", contype=0, conaffinity=0, group=visual_group,
                        material=material)
    vis.density = 0.0
    geoms, meshes = [], [f"{name}_visual"]
    for k, h in enumerate(pieces):
        mname = f"{name}/hull{k:02d}"
        spec.add_mesh(name=mname, uservert=np.asarray(h.vertices).ravel().tolist(),
                      userface=np.asarray(h.faces).ravel().tolist())
        g = body.add_geom(name=mname, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mname,
                          contype=contype, conaffinity=conaffinity, group=collision_group,
                          rgba=[0.9, 0.4, 0.2, 0.4])
        g.density = 0.0 if explicit_inertia else float(density)
        geoms.append(mname)
        meshes.append(mname)
    volume = float(mesh.volume) if closed else None
    mass = volume * density if volume is not None else None
    if explicit_inertia:
        if not closed:
            raise InputError(f"workpiece {name!r}: explicit_inertia needs a closed (watertight) "
                             "mesh")
        m = mesh.copy()
        m.density = density
        I = m.moment_inertia
        body.explicitinertial = True
        body.mass = float(m.mass)
        body.ipos = np.asarray(m.center_mass, dtype=float)
        body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    return MeshWorkpiece(name=name, visual_geom=f"{name}_visual", collision_geoms=tuple(geoms),
                         meshes=tuple(meshes), pieces=tuple(pieces), method=method,
                         volume=volume, mass=mass)
