"""The compiled MuJoCo model as the page's scene: the body tree with its joints (so the page
computes body poses from qpos itself, as ``mj_kinematics`` does), the visible geoms
(primitives and meshes) in the model's materials, the sites and the cameras.

Everything is in MuJoCo's own frames and units: lengths in m, quaternions (w, x, y, z), body
and geom poses relative to the parent body, z up. Geoms of groups 0-2 are the ones MuJoCo's
viewer shows by default (group 3 holds the cells' collision proxies) and are exported.
"""
from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

#: geom groups drawn (MuJoCo's default ``mjvOption.geomgroup``: 0, 1, 2 on)
VISIBLE_GROUPS = (0, 1, 2)
#: MuJoCo geom type -> the page's primitive name
GEOM_TYPES = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "plane",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
    int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
}
#: MuJoCo joint type -> the page's joint name
JOINT_TYPES = {int(mujoco.mjtJoint.mjJNT_FREE): "free", int(mujoco.mjtJoint.mjJNT_BALL): "ball",
               int(mujoco.mjtJoint.mjJNT_SLIDE): "slide", int(mujoco.mjtJoint.mjJNT_HINGE): "hinge"}
#: MuJoCo camera mode -> the page's camera mode (tracking modes are drawn as fixed)
CAMERA_MODES = {int(mujoco.mjtCamLight.mjCAMLIGHT_FIXED): "fixed",
                int(mujoco.mjtCamLight.mjCAMLIGHT_TRACK): "fixed",
                int(mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM): "fixed",
                int(mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODY): "targetbody",
                int(mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODYCOM): "targetbodycom"}


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(model, obj, i) or ""


def _floats(a: np.ndarray, nd: int = 7) -> list[float]:
    """A short list of floats for the JSON part, rounded to ``nd`` decimals (0.1 um in m)."""
    return [round(float(x), nd) for x in np.asarray(a, dtype=float).ravel()]


def geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    """The colour MuJoCo draws geom ``g`` in: its material's rgba when it has a material and its
    own rgba is the default (0.5, 0.5, 0.5, 1), else its own rgba (as ``mjv_updateScene``)."""
    rgba = model.geom_rgba[g]
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, (0.5, 0.5, 0.5, 1.0)):
        return model.mat_rgba[mat]
    return rgba


def body_label(model: mujoco.MjModel, g: int) -> str:
    """What clicking geom ``g`` names: its body ("r2/link4"), and the geom's own name when it
    has one that is not just the body's ("r2/link4 · r2/flange_plate_visual")."""
    body = _name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g])) or "world"
    geom = _name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
    return f"{body} · {geom}" if geom and geom != body else body


def export_model(model: mujoco.MjModel) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The page's model: (JSON-ready description, binary arrays). The arrays are the meshes'
    vertices ``mesh_vert`` (V, 3) float32 (m, in each mesh's frame) and faces ``mesh_face``
    (T, 3) uint32 (indices into the mesh's own vertices)."""
    bodies = []
    for b in range(model.nbody):
        joints = []
        for j in range(int(model.body_jntadr[b]), int(model.body_jntadr[b] + model.body_jntnum[b])):
            joints.append({"type": JOINT_TYPES[int(model.jnt_type[j])],
                           "qadr": int(model.jnt_qposadr[j]),
                           "axis": _floats(model.jnt_axis[j]), "pos": _floats(model.jnt_pos[j])})
        bodies.append({"name": _name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "world",
                       "parent": int(model.body_parentid[b]), "pos": _floats(model.body_pos[b]),
                       "quat": _floats(model.body_quat[b]), "mass": float(model.body_mass[b]),
                       "ipos": _floats(model.body_ipos[b]), "joints": joints})
    geoms = []
    for g in range(model.ngeom):
        kind = GEOM_TYPES.get(int(model.geom_type[g]))
        rgba = geom_rgba(model, g)
        if kind is None or int(model.geom_group[g]) not in VISIBLE_GROUPS or rgba[3] <= 0:
            continue
        item = {"id": g, "body": int(model.geom_bodyid[g]), "type": kind,
                "size": _floats(model.geom_size[g]), "pos": _floats(model.geom_pos[g]),
                "quat": _floats(model.geom_quat[g]), "rgba": _floats(rgba, 3),
                "label": body_label(model, g)}
        if kind == "mesh":
            item["mesh"] = int(model.geom_dataid[g])
        geoms.append(item)
    meshes = [{"v0": int(model.mesh_vertadr[k]), "nv": int(model.mesh_vertnum[k]),
               "f0": int(model.mesh_faceadr[k]), "nf": int(model.mesh_facenum[k])}
              for k in range(model.nmesh)]
    sites = {_name(model, mujoco.mjtObj.mjOBJ_SITE, s): {
        "body": int(model.site_bodyid[s]), "pos": _floats(model.site_pos[s]),
        "quat": _floats(model.site_quat[s])} for s in range(model.nsite)
        if _name(model, mujoco.mjtObj.mjOBJ_SITE, s)}
    cameras = [{"name": _name(model, mujoco.mjtObj.mjOBJ_CAMERA, c) or f"camera{c}",
                "body": int(model.cam_bodyid[c]), "pos": _floats(model.cam_pos[c]),
                "quat": _floats(model.cam_quat[c]), "fovy": float(model.cam_fovy[c]),
                "mode": CAMERA_MODES.get(int(model.cam_mode[c]), "fixed"),
                "target": int(model.cam_targetbodyid[c])} for c in range(model.ncam)]
    desc = {"bodies": bodies, "geoms": geoms, "meshes": meshes, "sites": sites,
            "cameras": cameras, "nq": int(model.nq), "qpos0": _floats(model.qpos0, 9),
            "extent": float(model.stat.extent), "center": _floats(model.stat.center)}
    arrays = {"mesh_vert": np.asarray(model.mesh_vert, dtype=np.float32).reshape(-1, 3),
              "mesh_face": np.asarray(model.mesh_face, dtype=np.uint32).reshape(-1, 3)}
    return desc, arrays
