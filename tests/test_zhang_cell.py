"""The two-robot cell built with MjSpec: tool sites = Python FK, pipe meshes, names, stepping."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dualweld_sim import robots
from dualweld_sim.errors import InputError
from dualweld_sim.cells.zhang2012 import model as zc

C = np.sqrt(0.5)
#: eq. (16) in metres: torch -45 deg about flange y, 303 mm along z; gripper 210 mm along z
T_E1_T1 = np.array([[C, 0, -C, 0], [0, 1, 0, 0], [C, 0, C, 0.303], [0, 0, 0, 1.0]])
T_E2_T2 = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.210], [0, 0, 0, 1.0]])
#: R2 upright at (1.7, 1.65, 0) m, turned -90 deg about z
T_R1_R2 = np.array([[0, 1, 0, 1.7], [-1, 0, 0, 1.65], [0, 0, 1, 0], [0, 0, 0, 1.0]])
#: our choice (eq. 14 is a pure translation): T2 on the axis of the start extension, half its
#: 0.25 m length before the bend, i.e. u = T2 + (-R, L/2, 0) = T2 + (-0.30, 0.125, 0) m
T_T2_U = np.array([[1, 0, 0, -0.30], [0, 1, 0, 0.125], [0, 0, 1, 0], [0, 0, 0, 1.0]])


@pytest.fixture(scope="module")
def cell():
    return zc.ZhangCellSpec(T_R1_R2=T_R1_R2, T_E1_T1=T_E1_T1, T_E2_T2=T_E2_T2, T_T2_u=T_T2_U,
                            pipe=zc.BentPipe(), floor_z=-1.3, pedestal_height=1.3)


@pytest.fixture(scope="module")
def model(cell):
    return zc.build_model(cell)


@pytest.fixture(scope="module")
def arm():
    return robots.get("zhang2012_arm")


def test_paper_cell_is_the_test_cell(cell):
    p = zc.paper_cell()
    for name in ("T_R1_R2", "T_E1_T1", "T_E2_T2", "T_T2_u"):
        np.testing.assert_allclose(getattr(p, name), getattr(cell, name), atol=1e-15)


def test_names_and_twelve_actuated_hinges(model):
    assert model.njnt == model.nu == 12
    assert np.all(model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
    for r in ("r1", "r2"):
        for i in range(1, 7):
            j = model.joint(f"{r}/joint{i}").id
            assert model.actuator(f"{r}/act{i}").trnid[0] == j
    assert sorted(model.actuator_trnid[:, 0].tolist()) == list(range(12))
    for site in ("r1/flange", "r2/flange", "torch_tip", "grip", "work_frame"):
        model.site(site)
    for body in ("torch", "gripper", "pipe", "r1/base", "r2/base"):
        model.body(body)
    for cam in ("weld_cam", "overview"):
        model.camera(cam)
    assert model.geom("floor").pos[2] == pytest.approx(-1.3)
    assert model.opt.timestep == pytest.approx(0.002)
    assert model.opt.gravity[2] == pytest.approx(-9.81)
    prefixes = {"torch": "torch/", "gripper": "gripper/", "pipe": "pipe/"}
    for g in range(model.ngeom):
        body = model.body(model.geom_bodyid[g]).name
        if body in prefixes:
            assert model.geom(g).name.startswith(prefixes[body])


def test_tool_sites_match_python_fk(model, cell, arm):
    data = mujoco.MjData(model)
    tip, wf, grip = (model.site(n).id for n in ("torch_tip", "work_frame", "grip"))
    rng = np.random.default_rng(3)
    q = rng.uniform(arm.limits.lower, arm.limits.upper, size=(200, 2, 6))
    T1 = arm.fk(q[:, 0]) @ cell.T_E1_T1
    Tg = cell.T_R1_R2 @ arm.fk(q[:, 1]) @ cell.T_E2_T2
    Tu = Tg @ cell.T_T2_u
    for k in range(len(q)):
        data.qpos[:] = q[k].ravel()
        mujoco.mj_kinematics(model, data)
        for site, T in ((tip, T1[k]), (wf, Tu[k]), (grip, Tg[k])):
            assert np.abs(data.site_xpos[site] - T[:3, 3]).max() < 1e-9
            assert np.abs(data.site_xmat[site].reshape(3, 3) - T[:3, :3]).max() < 1e-9


def _mesh_volume(model, geom: int) -> tuple[float, float]:
    """(volume of the geom's mesh, volume of its convex hull), m^3."""
    import trimesh

    mid = model.geom_dataid[geom]
    v = model.mesh_vert[model.mesh_vertadr[mid]:model.mesh_vertadr[mid] + model.mesh_vertnum[mid]]
    f = model.mesh_face[model.mesh_faceadr[mid]:model.mesh_faceadr[mid] + model.mesh_facenum[mid]]
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    vol = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
    return vol, float(trimesh.Trimesh(v, f).convex_hull.volume)


def test_pipe_pieces_are_convex_meshes_of_the_right_volume(model, cell):
    pipe = cell.pipe
    R, r, L, a = pipe.bend_radius, pipe.diameter / 2, pipe.straight_length, pipe.half_angle
    # a cylinder cut by two planes through points of its axis has volume pi r^2 x axis length
    axis_length = {"pipe/ext_start": L, "pipe/ext_end": L, "pipe/section1": R * np.tan(a),
                   "pipe/section2": 2 * R * np.tan(a), "pipe/section3": 2 * R * np.tan(a),
                   "pipe/section4": R * np.tan(a)}
    pipe_body = model.body("pipe").id
    col = [g for g in range(model.ngeom)
           if model.geom_bodyid[g] == pipe_body and model.geom_contype[g]]
    assert sorted(model.geom(g).name for g in col) == sorted(axis_length)
    for g in col:
        assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
        vol, hull = _mesh_volume(model, g)
        expect = np.pi * r**2 * axis_length[model.geom(g).name]
        assert vol > 0 and vol == pytest.approx(hull, rel=1e-6)        # convex
        assert vol == pytest.approx(expect, rel=0.01)                   # 48 facets: -0.3 %
    for g in range(model.ngeom):
        if model.geom_bodyid[g] == pipe_body and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            assert _mesh_volume(model, g)[0] > 0                        # visual shells, beads
    # the pipe's mass is that of its steel wall along the centreline
    centreline = 2 * L + 2 * len(pipe.mitre_angles) * R * np.tan(a)
    wall = np.pi * (r**2 - (r - pipe.wall) ** 2) * centreline * pipe.density
    assert model.body("pipe").mass[0] == pytest.approx(wall, rel=0.01)


def test_neighbouring_sections_meet_on_the_mitre_planes(cell):
    pieces = {p.name: p for p in cell.pipe.pieces()}
    n = zc.PIPE_SEGMENTS
    for k in range(1, len(cell.pipe.mitre_angles) + 1):
        end = pieces[f"pipe/section{k}"].solid_vertices[n:]      # ring B of section k
        start = pieces[f"pipe/section{k + 1}"].solid_vertices[:n]  # ring A of section k + 1
        np.testing.assert_allclose(end, start, rtol=0, atol=1e-12)
        m = cell.pipe.mitre_angles[k - 1]
        assert np.allclose(end @ [-np.sin(m), np.cos(m), 0.0], 0.0, atol=1e-12)


def test_torch_collision_geoms_stop_before_the_wire_tip(cell):
    spec = zc.build_spec(cell)
    probe = spec.body("torch").add_geom(name="tip_probe", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                                        size=[1e-5, 0, 0], pos=cell.T_E1_T1[:3, 3],
                                        contype=0, conaffinity=0)
    probe.density = 0.0
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    p = m.geom("tip_probe").id
    torch = m.body("torch").id
    col = [g for g in range(m.ngeom) if m.geom_bodyid[g] == torch and m.geom_contype[g]]
    assert len(col) >= 4
    dist = min(mujoco.mj_geomDistance(m, d, g, p, 1.0, None) for g in col)
    assert dist >= cell.nozzle_standoff


def test_collision_settings_and_excludes(model):
    col = (model.geom_contype | model.geom_conaffinity) > 0
    vis = model.geom_group == 2
    assert not np.any(col & vis)
    # MuJoCo 4 sums the pair's margins and gaps: constraints only on penetration, pairs
    # reported up to 2 x gap = CLEARANCE_MARGIN
    assert np.all(model.geom_margin[col] == 0.0)
    np.testing.assert_allclose(model.geom_gap[col], zc.CLEARANCE_MARGIN / 2)
    assert model.numeric("clearance_margin").data[0] == pytest.approx(zc.CLEARANCE_MARGIN)
    sig = set(model.exclude_signature.tolist())
    for a, b in (("gripper", "pipe"), ("torch", "r1/link6"), ("gripper", "r2/link6"),
                 ("world", "r1/base"), ("world", "r2/base")):
        ia, ib = sorted((model.body(a).id, model.body(b).id))
        assert ia * 65536 + ib in sig, (a, b)


def test_pedestals_stand_on_the_floor(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for r in ("r1", "r2"):
        g = model.geom(f"{r}/pedestal").id
        bottom = data.geom_xpos[g] - data.geom_xmat[g].reshape(3, 3)[:, 2] * model.geom_size[g, 1]
        top = data.geom_xpos[g] + data.geom_xmat[g].reshape(3, 3)[:, 2] * model.geom_size[g, 1]
        assert min(bottom[2], top[2]) == pytest.approx(-1.3, abs=1e-9)


def test_home_holds_for_500_steps_without_warnings(model):
    data = mujoco.MjData(model)
    key = model.key("home")
    mujoco.mj_resetDataKeyframe(model, data, key.id)
    mujoco.mj_forward(model, data)
    assert np.all(data.contact.dist[: data.ncon] >= 0.0)   # nothing touches at home
    for _ in range(500):
        data.ctrl[:] = key.qpos
        mujoco.mj_step(model, data)
    assert [w.number for w in data.warning] == [0] * len(data.warning)
    assert np.abs(data.qpos - key.qpos).max() < 1e-3


@pytest.mark.parametrize("kwargs, match", [
    ({"pipe": {"mitre_angles": tuple(np.deg2rad([10.0, 45.0, 75.0]))}}, "mitred bend"),
    ({"pipe": {"wall": 0.2}}, "wall"),
    ({"T_E1_T1": np.diag([1.0, 1.0, 2.0, 1.0])}, "T_E1_T1"),
    ({"pedestal_height": 1.0}, "pedestal_height"),
])
def test_bad_parameters_are_input_errors(kwargs, match):
    with pytest.raises(InputError, match=match):
        args = {"T_R1_R2": T_R1_R2, "T_E1_T1": T_E1_T1, "T_E2_T2": T_E2_T2, "T_T2_u": T_T2_U,
                "floor_z": -1.3}
        for k, v in kwargs.items():
            args[k] = zc.BentPipe(**v) if k == "pipe" else v
        zc.ZhangCellSpec(**args)


def test_a_tilted_robot_2_is_refused():
    T = T_R1_R2.copy()
    T[:3, :3] = T[:3, :3] @ np.diag([1.0, -1.0, -1.0])   # eq. (19)'s upside-down R2
    cell = zc.ZhangCellSpec(T_R1_R2=T, T_E1_T1=T_E1_T1, T_E2_T2=T_E2_T2, T_T2_u=T_T2_U)
    with pytest.raises(InputError, match="upright"):
        zc.build_spec(cell)
