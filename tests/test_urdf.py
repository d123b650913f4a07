"""Robots from URDF: the Table-1 arm (closed form) and the UR5e (DLS), MuJoCo import, refusals."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yourdfpy

from dualweld_sim import robots
from dualweld_sim.errors import InputError
from dualweld_sim.kinematics import dls
from dualweld_sim.kinematics.dh import DHChain, DHConvention, DHRow
from dualweld_sim.robots.arm import Arm
from dualweld_sim.robots.urdf import UrdfArm, UrdfRobot, load_robot
from dualweld_sim.robots.urdf_mjcf import names_of, urdf_to_mjcf

REPO = Path(__file__).resolve().parents[1]
T1_URDF = REPO / "models" / "zhang2012_arm" / "zhang2012_arm.urdf"
T1_MJCF = REPO / "models" / "zhang2012_arm" / "zhang2012_arm.xml"
UR_URDF = REPO / "models" / "ur5e" / "ur5e.urdf"
TOL = 1e-9

#: UR5e standard DH (d, a, alpha) as Universal Robots publishes it (support article 45257),
#: typed in here independently of scripts/gen_urdf.py
UR5E_PUBLISHED = ((0.1625, 0, np.pi / 2), (0, -0.425, 0), (0, -0.3922, 0),
                  (0.1333, 0, np.pi / 2), (0.0997, 0, -np.pi / 2), (0.0996, 0, 0))


def rot_angle(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation between the rotation parts of poses A, B (..., 4, 4)."""
    return np.linalg.norm(dls.rotvec(np.swapaxes(A[..., :3, :3], -1, -2) @ B[..., :3, :3]),
                          axis=-1)


def pose_diff(A: np.ndarray, B: np.ndarray) -> tuple[float, float]:
    """(max position difference m, max rotation angle rad) over poses A, B (..., 4, 4)."""
    return (float(np.abs(A[..., :3, 3] - B[..., :3, 3]).max()), float(rot_angle(A, B).max()))


def yourdfpy_fk(path: Path, q: np.ndarray, tool: str, base: str) -> np.ndarray:
    u = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)
    out = np.empty((len(q), 4, 4))
    for k, qk in enumerate(q):
        u.update_cfg(qk)
        out[k] = u.get_transform(tool, base)
    return out


def site_fk(model: mujoco.MjModel, q: np.ndarray, site: str = "flange",
            joints: tuple[str, ...] = tuple(f"joint{i}" for i in range(1, 7))) -> np.ndarray:
    data = mujoco.MjData(model)
    sid = model.site(site).id
    qadr = [model.jnt_qposadr[model.joint(j).id] for j in joints]
    out = np.tile(np.eye(4), (len(q), 1, 1))
    for k, qk in enumerate(q):
        data.qpos[qadr] = qk
        mujoco.mj_kinematics(model, data)
        out[k, :3, :3] = data.site_xmat[sid].reshape(3, 3)
        out[k, :3, 3] = data.site_xpos[sid]
    return out


@pytest.fixture(scope="module")
def ref():
    return robots.get("zhang2012_arm")


@pytest.fixture(scope="module")
def t1():
    return robots.get("zhang2012_arm_urdf")


@pytest.fixture(scope="module")
def ur():
    return robots.get("ur5e")


# ---------------------------------------------------------------------------------------------
# Table-1 arm
# ---------------------------------------------------------------------------------------------
def test_table1_fk_agrees_urdf_dh_mjcf_and_mujoco_import(ref, t1):
    q = np.random.default_rng(11).uniform(ref.limits.lower, ref.limits.upper, size=(300, 6))
    T_ref = ref.fk(q)
    figures = {
        "yourdfpy URDF": yourdfpy_fk(T1_URDF, q, "link6", "base"),
        "URDF chain": t1.urdf.chain.fk(q),
        "extracted DH": t1.fk(q),
        "MJCF flange site": site_fk(mujoco.MjModel.from_xml_path(str(T1_MJCF)), q),
        "MuJoCo URDF import": site_fk(urdf_to_mjcf(T1_URDF).compile(), q),
    }
    for label, T in figures.items():
        dp, dr = pose_diff(T, T_ref)
        print(f"Table-1 {label} vs robots.get('zhang2012_arm').fk: {dp:.2e} m, {dr:.2e} rad")
        assert dp < TOL and dr < TOL, label


def test_table1_urdf_bodies_match_the_mjcf():
    """Same masses, inertias and collision primitives per link as the generated MJCF."""
    a = mujoco.MjModel.from_xml_path(str(T1_MJCF))
    b = urdf_to_mjcf(T1_URDF).compile()

    def collision(m, body):
        out = []
        for g in np.flatnonzero((m.geom_bodyid == body) & (m.geom_group == 3)):
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, m.geom_quat[g])
            out.append((int(m.geom_type[g]), *np.round(m.geom_size[g], 9),
                        *np.round(m.geom_pos[g], 9), *np.round(np.abs(R[[2, 5, 8]]), 9)))
        return sorted(out)

    for i in range(1, 7):
        ia, ib = a.body(f"link{i}").id, b.body(f"link{i}").id
        assert a.body_mass[ia] == b.body_mass[ib]
        np.testing.assert_allclose(b.body_inertia[ib], a.body_inertia[ia], rtol=1e-12)
        np.testing.assert_allclose(b.body_ipos[ib], a.body_ipos[ia], atol=1e-12)
        assert collision(a, ia) == collision(b, ib)
    assert collision(a, a.body("base").id) == collision(b, b.body("base").id)


def test_table1_urdf_is_recognised_as_closed_form(ref, t1):
    assert isinstance(t1, UrdfArm) and isinstance(t1, Arm)
    assert t1.ik_method == "closed_form" and t1.urdf.layout_problem is None
    assert t1.urdf.joint_names == tuple(f"joint{i}" for i in range(1, 7))
    assert (t1.urdf.base_link, t1.urdf.tool_link) == ("base", "link6")
    for got, want in zip(t1.chain.rows, ref.chain.rows):
        np.testing.assert_allclose([got.alpha, got.a, got.d, got.theta_offset],
                                   [want.alpha, want.a, want.d, want.theta_offset], atol=1e-12)
    np.testing.assert_allclose(t1.chain.T_base, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(t1.chain.T_flange, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(t1.limits.lower, ref.limits.lower, atol=1e-15)
    np.testing.assert_allclose(t1.limits.upper, ref.limits.upper, atol=1e-15)
    np.testing.assert_allclose(t1.limits.max_speed, ref.limits.max_speed, atol=1e-15)


def test_table1_urdf_closed_form_ik_round_trip(t1):
    rng = np.random.default_rng(12)
    q = rng.uniform(t1.limits.lower, t1.limits.upper, size=(200, 6))
    T = t1.fk(q)
    for qk, Tk in zip(q, T):
        sols = t1.ik(Tk, q_ref=qk)
        assert len(sols)
        dp, dr = pose_diff(t1.fk(sols), np.broadcast_to(Tk, (len(sols), 4, 4)))
        assert dp < TOL and dr < TOL
        assert np.abs(sols[0] - qk).max() < 1e-7  # the generating joints come back first


def _rpy(R: np.ndarray) -> np.ndarray:
    return np.array([np.arctan2(R[2, 1], R[2, 2]), np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0])),
                     np.arctan2(R[1, 0], R[0, 0])])


def _origin(T: np.ndarray) -> str:
    return (f'<origin xyz="{" ".join(repr(float(v)) for v in T[:3, 3])}" '
            f'rpy="{" ".join(repr(float(v)) for v in _rpy(T[:3, :3]))}"/>')


def _random_rotation(rng) -> np.ndarray:
    Q, R = np.linalg.qr(rng.standard_normal((3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else -Q


def _reframed_urdf(ref, seed: int, flip_axis: int | None = None) -> str:
    """The Table-1 arm with every link frame moved (see below), a fixed mount link inside the
    chain, a fixed side branch and a fixed tool link = DH frame 6; ``flip_axis`` reverses the
    axis of that joint (1-based)."""
    rng = np.random.default_rng(seed)
    F = []
    for i, row in enumerate(ref.chain.rows):  # DH frame i in frame i-1 at q = 0 (offsets 0)
        T = np.eye(4)
        ca, sa = np.cos(row.alpha), np.sin(row.alpha)
        T[:3, :3] = [[1, 0, 0], [0, ca, -sa], [0, sa, ca]]
        T[:3, 3] = [row.a, -sa * row.d, ca * row.d]
        F.append(T)
    # link i's new frame is DH frame i turned by a random rotation and slid along its z (the
    # joint axis), so the joint axis still passes through the link origin as URDF requires
    G = [np.eye(4)]
    for _ in range(6):
        g = np.eye(4)
        g[:3, :3] = _random_rotation(rng)
        g[:3, 3] = [0.0, 0.0, rng.uniform(-0.3, 0.3)]
        G.append(g)
    mount = np.eye(4)
    mount[:3, :3] = _random_rotation(rng)
    mount[:3, 3] = rng.uniform(-0.5, 0.5, 3)
    inertial = ('<inertial><mass value="5"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" '
                'iyz="0" izz="0.1"/></inertial>')
    L = ['<robot name="reframed">', '<link name="base"/>']
    for i in range(1, 7):
        parent = "base" if i == 1 else f"link{i - 1}"
        O = np.linalg.inv(G[i - 1]) @ F[i - 1] @ G[i]
        if i == 3:  # a fixed mount link between link2 and joint 3
            L += ['<link name="mount"/>', '<joint name="mount_fixed" type="fixed">',
                  f'<parent link="link2"/><child link="mount"/>{_origin(mount)}</joint>']
            parent, O = "mount", np.linalg.inv(mount) @ O
        axis = G[i][:3, :3].T @ np.array([0.0, 0.0, 1.0])
        if flip_axis == i:
            axis = -axis
        lo, hi = float(ref.limits.lower[i - 1]), float(ref.limits.upper[i - 1])
        L += [f'<link name="link{i}">{inertial}</link>',
              f'<joint name="j{i}" type="revolute"><parent link="{parent}"/>'
              f'<child link="link{i}"/>{_origin(O)}'
              f'<axis xyz="{" ".join(repr(float(v)) for v in axis)}"/>'
              f'<limit lower="{lo!r}" upper="{hi!r}" effort="100" velocity="2"/></joint>']
    L += ['<link name="camera"/>', '<joint name="camera_fixed" type="fixed"><parent link="link3"/>'
          '<child link="camera"/><origin xyz="0.1 0.2 0.3" rpy="0.1 0.2 0.3"/></joint>',
          '<link name="tool"/>', '<joint name="tool_fixed" type="fixed"><parent link="link6"/>'
          f'<child link="tool"/>{_origin(np.linalg.inv(G[6]))}</joint>', "</robot>"]
    return "\n".join(L)


def test_reframed_table1_urdf_still_recognised(ref, tmp_path):
    path = tmp_path / "reframed.urdf"
    path.write_text(_reframed_urdf(ref, 3))
    arm = load_robot(path)
    assert arm.ik_method == "closed_form", arm.urdf.layout_problem
    assert arm.urdf.tool_link == "tool"
    q = np.random.default_rng(13).uniform(ref.limits.lower, ref.limits.upper, size=(100, 6))
    dp, dr = pose_diff(arm.fk(q), ref.fk(q))
    assert dp < TOL and dr < TOL
    dp, dr = pose_diff(yourdfpy_fk(path, q[:20], "tool", "base"), ref.fk(q[:20]))
    assert dp < TOL and dr < TOL
    for Tk in ref.fk(q[:30]):
        sols = arm.ik(Tk)
        assert len(sols)
        dp, dr = pose_diff(arm.fk(sols), np.broadcast_to(Tk, (len(sols), 4, 4)))
        assert dp < TOL and dr < TOL


def test_reversed_wrist_axis_is_still_closed_form(ref, tmp_path):
    """Reversing joint 5 only flips the sign of a free x axis: still the solver's layout."""
    path = tmp_path / "flip5.urdf"
    path.write_text(_reframed_urdf(ref, 4, flip_axis=5))
    arm = load_robot(path)
    assert arm.ik_method == "closed_form", arm.urdf.layout_problem
    q = np.random.default_rng(14).uniform(ref.limits.lower, ref.limits.upper, size=(50, 6))
    qf = q * [1, 1, 1, 1, -1, 1]  # q5 -> -q5 is the Table-1 arm
    dp, dr = pose_diff(arm.fk(qf), ref.fk(q))
    assert dp < TOL and dr < TOL
    for Tk in arm.fk(q[:20]):
        sols = arm.ik(Tk)
        dp, dr = pose_diff(arm.fk(sols), np.broadcast_to(Tk, (len(sols), 4, 4)))
        assert len(sols) and dp < TOL and dr < TOL


def test_reversed_elbow_axis_gets_the_closed_form_with_a_joint_sign(ref, tmp_path):
    """Joint 3 turning against joint 2 (as on every Fanuc and Motoman) is the closed-form layout
    with DH sign -1 on joint 3: theta_3 = -q_3 + offset. Complete: the generating joints are
    among the solutions, every solution reaches the pose."""
    path = tmp_path / "flip3.urdf"
    path.write_text(_reframed_urdf(ref, 4, flip_axis=3))
    robot = load_robot(path)
    assert isinstance(robot, UrdfArm) and robot.ik_method == "closed_form", \
        robot.urdf.layout_problem
    assert robot.ik_solver.name == "spherical"
    assert [r.sign for r in robot.chain.rows] == [1.0, 1.0, -1.0, 1.0, 1.0, 1.0]
    q = np.random.default_rng(14).uniform(ref.limits.lower, ref.limits.upper, size=(400, 6))
    dp, dr = pose_diff(robot.fk(q[:50]), yourdfpy_fk(path, q[:50], "tool", "base"))
    assert dp < TOL and dr < TOL
    qf = q * [1, 1, -1, 1, 1, 1]  # q3 -> -q3 is the Table-1 arm
    dp, dr = pose_diff(robot.fk(qf), ref.fk(q))
    assert dp < TOL and dr < TOL
    T = robot.urdf.chain.fk(qf)
    sols, ok = robot.ik_branches(T)
    gap = np.abs(np.angle(np.exp(1j * (sols - qf[:, None, :])))).max(axis=-1)
    assert np.where(ok, gap, np.inf).min(axis=1).max() < 1e-9
    dp, dr = pose_diff(robot.urdf.chain.fk(sols[ok]), np.repeat(T[:, None], 8, axis=1)[ok])
    assert dp < TOL and dr < TOL


def test_dls_solutions_are_closed_form_solutions(ref):
    """DLS on the Table-1 URDF (forced) finds only, and most of, the exact solutions."""
    robot = load_robot(T1_URDF, force_dls=True)
    assert robot.ik_method == "dls"
    rng = np.random.default_rng(15)
    q = rng.uniform(ref.limits.lower, ref.limits.upper, size=(30, 6))
    found = total = solved = 0
    for Tk in ref.fk(q):
        exact = ref.ik(Tk)
        sols = robot.ik(Tk)
        total += len(exact)
        if len(sols) == 0:
            continue
        solved += 1
        d = np.abs(sols[:, None, :] - exact[None, :, :]).max(axis=-1).min(axis=1)
        assert d.max() < 1e-7
        found += len(sols)
    print(f"forced DLS on the Table-1 URDF: {solved}/{len(q)} poses, {found}/{total} of the "
          "closed-form solutions found")
    assert solved >= 0.9 * len(q) and found >= 0.5 * total


# ---------------------------------------------------------------------------------------------
# UR5e
# ---------------------------------------------------------------------------------------------
def test_ur5e_fk_agrees_with_published_dh_and_mujoco_import(ur):
    q = np.random.default_rng(21).uniform(ur.limits.lower, ur.limits.upper, size=(300, 6))
    published = DHChain(rows=tuple(DHRow(alpha=al, a=a, d=d) for d, a, al in UR5E_PUBLISHED),
                        convention=DHConvention.STANDARD)
    T_ref = ur.fk(q)
    figures = {
        "UR published std DH": published.fk(q),
        "yourdfpy URDF": yourdfpy_fk(UR_URDF, q, "tool0", "base"),
        "extracted modified DH": ur.urdf.dh.fk(q),
        "MuJoCo URDF import": site_fk(urdf_to_mjcf(UR_URDF).compile(), q),
    }
    for label, T in figures.items():
        dp, dr = pose_diff(T, T_ref)
        print(f"UR5e {label} vs URDF chain FK: {dp:.2e} m, {dr:.2e} rad")
        assert dp < TOL and dr < TOL, label


def test_ur5e_takes_the_offset_wrist_closed_form(ur):
    assert isinstance(ur, UrdfArm) and ur.ik_method == "closed_form"
    assert ur.ik_solver.name == "offset_wrist" and "offset wrist" in ur.ik_description
    assert ur.urdf.joint_names[0] == "shoulder_pan_joint" and ur.urdf.tool_link == "tool0"
    np.testing.assert_allclose(ur.limits.max_speed, np.pi, rtol=1e-15)
    np.testing.assert_allclose(ur.urdf.effort, [150, 150, 150, 28, 28, 28])
    assert ur.jacobian(np.zeros(6)).shape == (6, 6)
    # the Jacobian of the DH description is the URDF chain's
    q = np.random.default_rng(23).uniform(ur.limits.lower, ur.limits.upper, size=(20, 6))
    np.testing.assert_allclose(ur.jacobian(q), ur.urdf.chain.jacobian(q), atol=1e-12)


def test_ur5e_dls_ik_round_trip():
    ur = load_robot(UR_URDF, force_dls=True)
    assert isinstance(ur, UrdfRobot) and ur.ik_method == "dls"
    rng = np.random.default_rng(22)
    q = rng.uniform(ur.limits.lower, ur.limits.upper, size=(120, 6))
    T = ur.fk(q)
    solved = 0
    worst = 0.0
    for qk, Tk in zip(q, T):
        sols = ur.ik(Tk)
        if len(sols) == 0:
            continue
        solved += 1
        assert np.all(ur.in_range(sols))
        dp, dr = pose_diff(ur.fk(sols), np.broadcast_to(Tk, (len(sols), 4, 4)))
        worst = max(worst, dp, dr)
        assert dp < TOL and dr < TOL
    rate = solved / len(q)
    print(f"UR5e DLS IK: {solved}/{len(q)} poses solved ({rate:.1%}) from the default seeds, "
          f"worst FK error {worst:.1e}")
    assert rate >= 0.95


def test_ur5e_ik_sorted_by_weighted_distance_and_track(ur):
    q0 = np.array([0.3, -1.2, 1.4, -1.6, -1.5, 0.2])
    T0 = ur.fk(q0)
    sols = ur.ik(T0, q_ref=q0)
    assert np.abs(sols[0] - q0).max() < 1e-7
    d = np.sum(ur.weights * np.abs(sols - q0), axis=-1)
    assert np.all(np.diff(d) >= 0)
    # a 10 cm straight line, constant orientation
    T = np.repeat(T0[None], 40, axis=0)
    T[:, :3, 3] += np.linspace(0, 1, 40)[:, None] * np.array([0.1, 0.0, -0.05])
    res = ur.track(T, q0)
    assert res.ok.all() and res.max_step.max() < 0.05
    dp, dr = pose_diff(ur.fk(res.q), T)
    assert dp < TOL and dr < TOL
    q_b, ok = ur.ik_branches(T0)
    assert ok.any() and q_b.shape == (8, 6)


# ---------------------------------------------------------------------------------------------
# MuJoCo conversion
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("path", [T1_URDF, UR_URDF], ids=["table1", "ur5e"])
def test_mujoco_model_plugs_into_the_simulation(path):
    spec = urdf_to_mjcf(path)
    model = spec.compile()
    robot = load_robot(path)
    assert model.njnt == model.nu == 6
    for i in range(1, 7):
        jnt = model.joint(f"joint{i}")
        assert model.body(model.jnt_bodyid[jnt.id]).name == f"link{i}"
        assert model.jnt_limited[jnt.id] and model.jnt_actgravcomp[jnt.id]
        np.testing.assert_allclose(jnt.range, [robot.limits.lower[i - 1],
                                               robot.limits.upper[i - 1]], atol=1e-12)
        act = model.actuator(f"act{i}")
        assert act.trnid[0] == jnt.id
        np.testing.assert_allclose(act.ctrlrange, jnt.range, atol=1e-12)
        assert act.gainprm[0] > 0 and -act.biasprm[2] > 0
    assert model.body("base").id and model.site("flange").id >= 0
    vis, col = model.geom_group == 2, model.geom_group == 3
    assert vis.sum() > 0 and vis.sum() == col.sum()
    assert not np.any(model.geom_contype[vis] | model.geom_conaffinity[vis])
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    home = model.key("home").qpos.copy()
    for _ in range(300):
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert np.abs(data.qpos - home).max() < 1e-3


def test_mujoco_import_without_the_extension_keeps_links_and_visuals(tmp_path):
    text = UR_URDF.read_text()
    stripped = "\n".join(line for line in text.splitlines() if "<mujoco>" not in line)
    path = tmp_path / "bare.urdf"
    path.write_text(stripped)
    model = urdf_to_mjcf(path).compile()
    assert model.body("tool0").id > 0 and (model.geom_group == 2).sum() > 0
    q = np.random.default_rng(23).uniform(-3, 3, size=(20, 6))
    dp, dr = pose_diff(site_fk(model, q), load_robot(path).fk(q))
    assert dp < TOL and dr < TOL
    assert names_of(path).joints["elbow_joint"] == "joint3"


# ---------------------------------------------------------------------------------------------
# Refusals
# ---------------------------------------------------------------------------------------------
_LIMIT = '<limit lower="-1" upper="1" effort="10" velocity="1"/>'


def _urdf(joints: list[tuple[str, str, str, str]], extra: str = "") -> str:
    """joints: (name, type, parent, child); every child link gets a small inertial."""
    links = {"base"} | {c for _, _, _, c in joints} | {p for _, _, p, _ in joints}
    L = ['<robot name="r">'] + [f'<link name="{n}"/>' for n in sorted(links)]
    for name, kind, parent, child in joints:
        lim = _LIMIT if kind in ("revolute", "prismatic") else ""
        L.append(f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
                 f'<child link="{child}"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>{lim}'
                 "</joint>")
    return "\n".join(L + [extra, "</robot>"])


def _serial(types: list[str]) -> list[tuple[str, str, str, str]]:
    return [(f"j{i + 1}", t, "base" if i == 0 else f"l{i}", f"l{i + 1}")
            for i, t in enumerate(types)]


@pytest.mark.parametrize("joints, message", [
    (_serial(["revolute", "revolute", "prismatic", "revolute", "revolute", "revolute"]),
     "joint 'j3' is prismatic"),
    (_serial(["revolute"] * 5), "has 5 actuated joints; a 6-axis arm needs exactly 6"),
    (_serial(["revolute"] * 6) + [("k1", "revolute", "l2", "m1")],
     "not a serial chain: joints 'k1' and 'j6' are on different branches, which split at "
     "link 'l2'"),
    (_serial(["revolute"] * 5 + ["continuous"]), "joint 'j6' is continuous"),
    (_serial(["revolute"] * 5 + ["floating"]), "joint 'j6' has type 'floating'"),
], ids=["prismatic", "five_joints", "branching", "continuous", "floating"])
def test_refuses_other_structures(tmp_path, joints, message):
    path = tmp_path / "bad.urdf"
    path.write_text(_urdf(joints))
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_robot(path)


def test_refuses_missing_limits(tmp_path):
    text = _urdf(_serial(["revolute"] * 6))
    path = tmp_path / "nolimit.urdf"
    path.write_text(text.replace(_LIMIT, "", 1))
    with pytest.raises(InputError, match="joint 'j1' has no <limit>"):
        load_robot(path)
    path.write_text(text.replace(_LIMIT, '<limit effort="10" velocity="1"/>', 1))
    with pytest.raises(InputError, match="joint 'j1' is missing its position limits"):
        load_robot(path)
    path.write_text(text.replace(_LIMIT, '<limit lower="-1" upper="1" effort="10"/>', 1))
    with pytest.raises(InputError, match="joint 'j1' is missing its velocity limit"):
        load_robot(path)
    with pytest.raises(InputError, match="does not exist"):
        load_robot(tmp_path / "none.urdf")


# ---------------------------------------------------------------------------------------------
# Generated files
# ---------------------------------------------------------------------------------------------
def test_committed_urdf_files_are_generated():
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "gen_urdf.py"), "--check"],
                         capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 0, out.stdout + out.stderr
    for path in (T1_URDF, UR_URDF):
        assert "generated by scripts/gen_urdf.py; do not edit" in path.read_text()


def test_rotvec_matches_scipy_near_zero_and_pi():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(24)
    axes = rng.standard_normal((50, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi, 20), np.full(10, 1e-9), np.full(10, np.pi),
                             np.pi - rng.uniform(0, 1e-7, 10)])
    R = Rotation.from_rotvec(axes * angles[:, None]).as_matrix()
    got = dls.rotvec(R)
    # at exactly pi, +-axis are the same rotation
    back = Rotation.from_rotvec(got).as_matrix()
    np.testing.assert_allclose(back, R, atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), angles, atol=1e-7)
