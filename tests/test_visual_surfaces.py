"""No z-fighting: visible geoms that move together never share a coincident surface.

Two drawn surfaces that lie in the same plane (same outward normal) over a common area cannot be
ordered by the depth test: the renderer shows a pose-dependent, frame-to-frame flickering speckle
of both colours there (the turret boxes of both arms used to be flush with their dark joint-2
motor drums). Checked on the geometry, not on pixels: box faces and cylinder caps (exact
polygon/disc overlap in the common plane) and coaxial cylinder or capsule sides of equal radius,
for every pair of geoms drawn by default (groups the default ``MjvOption`` shows, alpha > 0) on
one rigid body (bodies welded without a joint count as one). Faces pressed flat against a floor
plane, facing it, are never seen and are skipped (the pedestal and its foot plate both stand on
the floor). Meshes are not checked.
"""
from __future__ import annotations

import itertools
from pathlib import Path

import mujoco
import numpy as np
import pytest

from dualweld_sim import pipeline
from dualweld_sim import scene as scene_mod

REPO = Path(__file__).resolve().parents[1]
#: two surfaces closer than this (m) along their common normal count as coincident: well above
#: the depth resolution at the cameras' distances (~3e-5 m at 3 m), ten times below the 1 mm the
#: generators pull a flush visual face back by
PLANE_TOL = 1e-4
#: overlaps narrower than this (m) are edges touching, not a shared area
AREA_TOL = 1e-6

G = mujoco.mjtGeom


def _drawn(model: mujoco.MjModel) -> list[int]:
    shown = mujoco.MjvOption().geomgroup
    out = []
    for g in range(model.ngeom):
        grp = int(model.geom_group[g])
        m = model.geom_matid[g]
        alpha = model.mat_rgba[m, 3] if m >= 0 else model.geom_rgba[g, 3]
        if 0 <= grp < len(shown) and shown[grp] and alpha > 0:
            out.append(g)
    return out


def _rigid_root(model: mujoco.MjModel, b: int) -> int:
    while b != 0 and model.body_jntnum[b] == 0:
        b = int(model.body_parentid[b])
    return b


def _faces(model, data, g):
    """Flat faces of geom g in world: (centre, outward normal, u, v, shape) with shape
    ("rect", hu, hv) along u, v or ("disc", r)."""
    c, R, s = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
    if model.geom_type[g] == G.mjGEOM_BOX:
        for k in range(3):
            i, j = (x for x in range(3) if x != k)
            for sg in (1.0, -1.0):
                yield c + sg * s[k] * R[:, k], sg * R[:, k], R[:, i], R[:, j], ("rect", s[i], s[j])
    elif model.geom_type[g] == G.mjGEOM_CYLINDER:
        for sg in (1.0, -1.0):
            yield c + sg * s[1] * R[:, 2], sg * R[:, 2], R[:, 0], R[:, 1], ("disc", s[0])


def _corners(f):
    c, _n, u, v, (_k, hu, hv) = f
    return np.array([c + a * hu * u + b * hv * v for a, b in ((1, 1), (-1, 1), (-1, -1),
                                                              (1, -1))])


def _rect_point_distance(f, p) -> float:
    c, _n, u, v, (_k, hu, hv) = f
    d = p - c
    return float(np.hypot(max(abs(d @ u) - hu, 0.0), max(abs(d @ v) - hv, 0.0)))


def _overlap(fa, fb) -> bool:
    """Do two faces lie in one plane, facing the same way, over a common area?"""
    if fa[1] @ fb[1] < 1 - 1e-9 or abs(fa[1] @ (fb[0] - fa[0])) > PLANE_TOL:
        return False
    ka, kb = fa[4][0], fb[4][0]
    if ka == "disc" and kb == "disc":
        return np.linalg.norm(fb[0] - fa[0]) < fa[4][1] + fb[4][1] - AREA_TOL
    if ka == "disc" or kb == "disc":
        rect, disc = (fb, fa) if ka == "disc" else (fa, fb)
        return _rect_point_distance(rect, disc[0]) < disc[4][1] - AREA_TOL
    A, B = _corners(fa), _corners(fb)   # two rectangles in one plane: separating axes
    for axis in (fa[2], fa[3], fb[2], fb[3]):
        pa, pb = A @ axis, B @ axis
        if min(pa.max(), pb.max()) - max(pa.min(), pb.min()) < AREA_TOL:
            return False
    return True


def _coaxial_sides(model, data, g, h) -> bool:
    """Cylinders/capsules with one axis and radius whose sides overlap along it."""
    kinds = (G.mjGEOM_CYLINDER, G.mjGEOM_CAPSULE)
    if model.geom_type[g] not in kinds or model.geom_type[h] not in kinds:
        return False
    if abs(model.geom_size[g, 0] - model.geom_size[h, 0]) > PLANE_TOL:
        return False
    za, zb = (data.geom_xmat[x].reshape(3, 3)[:, 2] for x in (g, h))
    if abs(za @ zb) < 1 - 1e-9:
        return False
    d = data.geom_xpos[h] - data.geom_xpos[g]
    if np.linalg.norm(d - (d @ za) * za) > PLANE_TOL:
        return False
    lo = max(-model.geom_size[g, 1], d @ za - model.geom_size[h, 1])
    hi = min(model.geom_size[g, 1], d @ za + model.geom_size[h, 1])
    return hi - lo > AREA_TOL


def _on_a_floor(model, data, f) -> bool:
    for p in np.flatnonzero(model.geom_type == G.mjGEOM_PLANE):
        n = data.geom_xmat[p].reshape(3, 3)[:, 2]
        if f[1] @ n < -1 + 1e-9 and abs(n @ (f[0] - data.geom_xpos[p])) < PLANE_TOL:
            return True
    return False


def _label(model, g) -> str:
    name = model.geom(g).name or f"geom {g}"
    mat = model.mat(model.geom_matid[g]).name if model.geom_matid[g] >= 0 else "rgba"
    return f"{name} ({mujoco.mjtGeom(model.geom_type[g]).name[7:].lower()}, {mat}) on " \
           f"{model.body(model.geom_bodyid[g]).name}"


def coincident_surfaces(model: mujoco.MjModel) -> list[str]:
    """Every pair of drawn geoms of one rigid body with a coincident surface, described."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    drawn = _drawn(model)
    root = {g: _rigid_root(model, int(model.geom_bodyid[g])) for g in drawn}
    faces = {g: [f for f in _faces(model, data, g) if not _on_a_floor(model, data, f)]
             for g in drawn}
    found = []
    for g, h in itertools.combinations(drawn, 2):
        if root[g] != root[h]:
            continue
        for fa, fb in itertools.product(faces[g], faces[h]):
            if _overlap(fa, fb):
                found.append(f"{_label(model, g)} and {_label(model, h)}: flush faces at "
                             f"{np.round(fa[0], 4).tolist()}, normal {np.round(fa[1], 3).tolist()}")
        if _coaxial_sides(model, data, g, h):
            found.append(f"{_label(model, g)} and {_label(model, h)}: coincident sides")
    return found


def test_the_detector_finds_a_box_flush_with_a_drum():
    """The old link1 of the Table-1 arm (turret box flush with the motor drum's end caps)."""
    xml = """<mujoco><worldbody><body><joint/>
      <geom type="box" pos="0.12 -0.2 -0.16" size="0.2 0.09 0.12"/>
      <geom type="cylinder" fromto="0.25 -0.29 0 0.25 -0.11 0" size="0.17"/>
      <geom type="cylinder" fromto="0.25 0.11 0 0.25 0.3 0" size="0.17"/>
      <geom type="box" pos="0.25 0.4 0" size="0.17 0.1 0.17" group="3"/>
    </body></worldbody></mujoco>"""
    found = coincident_surfaces(mujoco.MjModel.from_xml_string(xml))
    assert len(found) == 2 and all("flush faces" in s for s in found), found
    # pulled back by 1 mm, or drawn by a hidden group: nothing
    xml = xml.replace('size="0.2 0.09 0.12"', 'size="0.2 0.0895 0.12"')
    assert coincident_surfaces(mujoco.MjModel.from_xml_string(xml)) == []


@pytest.mark.parametrize("rel", ["zhang2012_arm/scene.xml", "fdv8/scene.xml",
                                 "rotary_positioner/scene.xml",
                                 "tilt_rotate_positioner/scene.xml"])
def test_generated_models_have_no_coincident_visual_surfaces(rel):
    model = mujoco.MjModel.from_xml_path(str(REPO / "models" / rel))
    assert coincident_surfaces(model) == []


@pytest.mark.parametrize("rel", ["zhang2012_arm/zhang2012_arm.urdf", "ur5e/ur5e.urdf"])
def test_urdf_arms_as_loaded_have_no_coincident_visual_surfaces(rel):
    """The URDFs (scripts/gen_urdf.py) through the converter the code uses (visual group 2,
    collision group 3, as the generated MJCF)."""
    from dualweld_sim.robots.urdf_mjcf import urdf_to_mjcf

    model = urdf_to_mjcf(REPO / "models" / rel).compile()
    assert coincident_surfaces(model) == []


@pytest.mark.parametrize("name", ["zhang2012_seam2", "my2019_fdv8_helix"])
def test_cells_have_no_coincident_visual_surfaces(name):
    """The cells add tools, the gripper, workpieces and pedestals fitted to the floor."""
    sc = scene_mod.load(REPO / "scenes" / f"{name}.toml")
    build = pipeline.build_cell_model
    _spec, model = build(sc)
    assert coincident_surfaces(model) == []
