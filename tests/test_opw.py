"""OPW robots (robots/opw.py) against opw_kinematics' published data (Jmeyer1292/opw_kinematics
0.5.5, Apache-2.0), ikfast, our DH and URDF kinematics, and the scene table."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from arm_tables import write_urdf
from dualweld_sim import robots
from dualweld_sim.errors import InputError
from dualweld_sim.kinematics import ik_spherical
from dualweld_sim.robots import opw
from dualweld_sim.robots.arm import JointLimits
from dualweld_sim.robots.urdf import load_robot

DATA = Path(__file__).resolve().parent / "data"
TOL = 1e-9
FREE = JointLimits(lower=np.full(6, -np.pi), upper=np.full(6, np.pi), max_speed=np.ones(6))


def angle_gap(a, b):
    return np.abs(np.angle(np.exp(1j * (a - b))))


@pytest.fixture(scope="module")
def examples():
    return {k: opw.make_arm(k, p, FREE) for k, p in opw.OPW_EXAMPLES.items()}


def test_kuka_kr6_forward_kinematics_matches_opw_kinematics_published_pose():
    """test/sign_corrections_tests.cpp: q = 0.2 rad on every joint, the pose copied there from
    MoveIt (float precision, compared to 1e-5 as that test does)."""
    T = opw.forward(opw.OPW_EXAMPLES["kuka_kr6_r700_sixx"], np.full(6, 0.2))
    want = np.array([[-0.5965795, 0.000371195, 0.8025539, 0.7341169],
                     [-0.2724458, 0.9405218, -0.202958, -0.1520347],
                     [-0.7548948, -0.3397331, -0.5609949, 0.182639]])
    np.testing.assert_allclose(T[:3], want, atol=1e-5)


@pytest.mark.parametrize("key", sorted(opw.OPW_EXAMPLES))
def test_opw_fk_is_the_dh_and_urdf_chain_fk(examples, key):
    arm = examples[key]
    q = np.random.default_rng(1).uniform(-np.pi, np.pi, size=(1000, 6))
    T = arm.fk(q)
    assert np.abs(arm.chain.fk(q) - T).max() < 1e-12
    assert np.abs(arm.opw.urdf_chain().fk(q) - T).max() < 1e-12
    assert arm.ik_solver.name == "spherical"


@pytest.mark.parametrize("key", sorted(opw.OPW_EXAMPLES))
def test_opw_ik_complete_and_equal_to_the_dh_closed_form(examples, key):
    """1000 random configurations (opw_kinematics' own test draws q in [-pi, pi]): the
    generating joints are among the 8 solutions within 1e-9 rad, each solution's FK is the
    pose, and the solution set is the spherical solver's on the DH chain, solution for solution."""
    arm = examples[key]
    q = np.random.default_rng(2).uniform(-np.pi, np.pi, size=(1000, 6))
    T = arm.fk(q)
    sols, ok = arm.ik_branches(T)
    gap = angle_gap(sols, q[:, None]).max(axis=-1)
    assert np.where(ok, gap, np.inf).min(axis=1).max() < TOL
    assert np.abs(arm.fk(sols[ok]) - np.repeat(T[:, None], 8, axis=1)[ok]).max() < TOL
    dh, dok = ik_spherical.ik_all(arm.chain, T)
    assert np.array_equal(ok.sum(axis=1), dok.sum(axis=1))
    for k in range(0, 1000, 10):
        a, b = sols[k][ok[k]], dh[k][dok[k]]
        d = angle_gap(a[:, None], b[None]).max(axis=-1)
        assert d.min(axis=1).max() < TOL and d.min(axis=0).max() < TOL


def _ikfast_grid():
    rows: dict[int, list] = {}
    for line in (DATA / "opw_irb2400_ikfast_grid.txt").read_text().splitlines():
        if line.startswith("#"):
            continue
        f = line.split()
        rows.setdefault(int(f[0]), [])
        if f[1] != "none":
            rows[int(f[0])].append([float(v) for v in f[1:]])
    return rows


def test_irb2400_solutions_are_ikfasts_on_the_opw_kinematics_grid():
    """opw_kinematics' abb2400_ikfast_tests grid (every 101st of its 40,000 poses): the same
    number of solutions as ikfast at every pose, each within 1e-9 rad of one of ikfast's."""
    grid = _ikfast_grid()
    idx = np.array(sorted(grid))
    T = np.tile(np.eye(4), (len(idx), 1, 1))
    T[:, 0, 3] = 0.75
    T[:, 1, 3] = (idx % 100) * 0.01 - 0.5
    T[:, 2, 3] = 0.5 + (idx // 100) * 0.01
    sols, ok = opw.inverse(opw.OPW_EXAMPLES["abb_irb2400_10"], T)
    total = 0
    for k, i in enumerate(idx):
        ref = np.array(grid[i]).reshape(-1, 6)
        mine = sols[k][ok[k]]
        assert len(mine) == len(ref), i
        total += len(ref)
        if len(ref):
            d = angle_gap(mine[:, None], ref[None]).max(axis=-1)
            assert d.min(axis=1).max() < TOL and d.min(axis=0).max() < TOL, i
    print(f"IRB2400 grid: {len(idx)} poses, {total} solutions, all equal to ikfast's")
    assert len(idx) == 397 and total > 1000


@pytest.mark.parametrize("urdf, key", [("abb_irb2400", "abb_irb2400_opw"),
                                       ("kuka_kr6r700sixx", "kuka_kr6_r700_sixx_opw")])
def test_bundled_opw_robots_match_the_ros_industrial_urdfs(tmp_path, urdf, key):
    """The OPW parameter set and the ros-industrial URDF are the same arm: FK at 1000 random
    in-range configurations (the IRB2400 URDF's tool0 pitch is 1.57079632679, ~1e-12 off
    pi/2), same joint ranges and speeds."""
    ros = load_robot(write_urdf(urdf, tmp_path))
    arm = robots.get(key)
    q = np.random.default_rng(3).uniform(arm.limits.lower, arm.limits.upper, size=(1000, 6))
    assert np.abs(arm.fk(q) - ros.urdf.chain.fk(q)).max() < 1e-11
    np.testing.assert_allclose(arm.limits.lower, ros.limits.lower, atol=1e-12)
    np.testing.assert_allclose(arm.limits.max_speed, ros.limits.max_speed, atol=1e-12)
    assert "OPW" in robots.ik_summary(arm)


def test_opw_urdf_text_loads_as_the_same_closed_form_arm(tmp_path):
    arm = robots.get("kuka_kr6_r700_sixx_opw")
    path = tmp_path / "kr6_opw.urdf"
    path.write_text(arm.urdf_text())
    back = load_robot(path)
    assert back.ik_method == "closed_form" and back.urdf.tool_link == "tool0"
    q = np.random.default_rng(4).uniform(arm.limits.lower, arm.limits.upper, size=(200, 6))
    assert np.abs(back.fk(q) - arm.fk(q)).max() < 1e-12
    np.testing.assert_array_equal(back.limits.upper, arm.limits.upper)


def test_opw_wrist_singularity_takes_joint_4_from_the_reference():
    p = opw.OPW_EXAMPLES["abb_irb2400_10"]
    q = np.array([0.3, 0.4, -0.2, 0.7, 0.0, -0.5])
    T = opw.forward(p, q)
    sols, ok = opw.inverse(p, T, theta4_ref=0.7)
    assert np.abs(opw.forward(p, sols[ok]) - T).max() < TOL
    assert angle_gap(sols[ok], q).max(axis=-1).min() < TOL


def _table(**over):
    t = {"a1_mm": 100, "a2_mm": -135, "b_mm": 0, "c1_mm": 615, "c2_mm": 705, "c3_mm": 755,
         "c4_mm": 85, "offsets_deg": [0, 0, -90, 0, 0, 0], "signs": [1, 1, 1, 1, 1, 1],
         "lower_deg": [-180, -100, -60, -200, -120, -400],
         "upper_deg": [180, 110, 65, 200, 120, 400],
         "speed_deg_s": [150, 150, 150, 360, 360, 450]}
    t.update(over)
    return {k: v for k, v in t.items() if v is not None}


def test_scene_opw_table_builds_the_arm():
    arm = opw.from_table(_table(), "scene.toml:12: [robots.r1] opw", name="irb2400")
    ref = opw.OPW_EXAMPLES["abb_irb2400_10"]
    q = np.random.default_rng(5).uniform(arm.limits.lower, arm.limits.upper, size=(100, 6))
    assert np.abs(arm.fk(q) - opw.forward(ref, q)).max() < 1e-12
    np.testing.assert_allclose(np.rad2deg(arm.limits.upper), [180, 110, 65, 200, 120, 400])
    np.testing.assert_allclose(np.rad2deg(arm.limits.max_speed)[3], 360.0)


@pytest.mark.parametrize("over, message", [
    ({"a9_mm": 1}, "unknown opw key"),
    ({"c2_mm": None}, "needs c2_mm"),
    ({"c3_mm": float("nan")}, "finite number"),
    ({"signs": [1, 1, 0, 1, 1, 1]}, r"\+1 or -1"),
    ({"lower_deg": [0, 0, 0]}, "6 finite numbers"),
    ({"upper_deg": [-180, 110, 65, 200, 120, 400]}, "below upper_deg"),
    ({"speed_deg_s": [150, 0, 150, 360, 360, 450]}, "> 0"),
    ({"c2_mm": -5}, "c2"),
])
def test_scene_opw_table_refusals_name_the_key(over, message):
    with pytest.raises(InputError, match=message) as exc:
        opw.from_table(_table(**over), "scene.toml:12: [robots.r1] opw")
    assert str(exc.value).startswith("scene.toml:12: [robots.r1] opw")


def test_opw_urdf_converts_to_a_mujoco_arm_whose_flange_is_the_opw_fk(tmp_path):
    import mujoco

    from dualweld_sim.robots.urdf_mjcf import urdf_to_mjcf

    arm = robots.get("abb_irb2400_opw")
    path = tmp_path / "irb2400_opw.urdf"
    path.write_text(arm.urdf_text())
    model = urdf_to_mjcf(path).compile()
    data = mujoco.MjData(model)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "flange")
    q = np.random.default_rng(6).uniform(arm.limits.lower, arm.limits.upper, size=(30, 6))
    worst = 0.0
    for qk, Tk in zip(q, arm.fk(q)):
        data.qpos[:6] = qk
        mujoco.mj_kinematics(model, data)
        worst = max(worst, np.abs(data.site_xpos[site] - Tk[:3, 3]).max(),
                    np.abs(data.site_xmat[site].reshape(3, 3) - Tk[:3, :3]).max())
    assert model.nq == 6 and worst < 1e-12
    assert np.all(model.body_mass[model.jnt_bodyid] > 0)  # every moving link has mass
