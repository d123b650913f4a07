"""Closed-form IK on real arm layouts: joint signs (Fanuc, Motoman joint 3 against joint 2), the
UR offset wrist, completeness on 1000 random in-range configurations, and the Fanuc J2/J3
controller mapping."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from arm_tables import ARMS, write_urdf
from dualweld_sim import robots
from dualweld_sim.kinematics import branches, closed_form, dls, ik_offset_wrist
from dualweld_sim.kinematics.dh import DHChain, DHRow
from dualweld_sim.robots import controller_joints
from dualweld_sim.robots.urdf import UrdfArm, load_robot

N_CONFIGS = 1000
TOL = 1e-9


def angle_gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| per element, modulo 2 pi (rad)."""
    return np.abs(np.angle(np.exp(1j * (a - b))))


def completeness(robot, q: np.ndarray, fk) -> tuple[float, float, np.ndarray]:
    """(largest distance from each generating q to its nearest solution (rad), largest FK
    residual of any solution (m / rotation entry), solutions per pose)."""
    T = fk(q)
    sols, ok = robot.ik_branches(T)
    gap = angle_gap(sols, q[:, None, :]).max(axis=-1)
    worst_gen = float(np.where(ok, gap, np.inf).min(axis=1).max())
    res = np.abs(fk(sols[ok]) - np.repeat(T[:, None], sols.shape[1], axis=1)[ok]).max()
    return worst_gen, float(res), ok.sum(axis=1)


@pytest.fixture(scope="module")
def real_arms(tmp_path_factory):
    folder = tmp_path_factory.mktemp("arms")
    return {name: load_robot(write_urdf(name, folder)) for name in ARMS}


@pytest.mark.parametrize("name", sorted(ARMS))
def test_real_spherical_wrist_arms_get_the_complete_closed_form(real_arms, name):
    """Every arm, Fanuc and Motoman included, is closed form; on 1000 random in-range
    configurations the generating joints are among the solutions within 1e-9 rad and every
    solution reaches the pose (the URDF chain's own FK) within 1e-9."""
    arm = real_arms[name]
    assert isinstance(arm, UrdfArm) and arm.ik_solver.name == "spherical", \
        arm.urdf.layout_problem
    q = np.random.default_rng(sum(map(ord, name))).uniform(arm.limits.lower, arm.limits.upper,
                                                            size=(N_CONFIGS, 6))
    worst_gen, res, count = completeness(arm, q, arm.urdf.chain.fk)
    print(f"{name}: generating joints within {worst_gen:.1e} rad, FK residual {res:.1e}, "
          f"{count.mean():.2f} solutions per pose")
    assert worst_gen < TOL and res < TOL
    assert count.min() >= 1 and count.max() <= 8
    # the DH description with its signs is the URDF chain, Jacobian included
    np.testing.assert_allclose(arm.fk(q[:50]), arm.urdf.chain.fk(q[:50]), atol=1e-12)
    np.testing.assert_allclose(arm.jacobian(q[:50]), arm.urdf.chain.jacobian(q[:50]),
                               atol=1e-12)


def test_joint_3_against_joint_2_carries_dh_sign_minus_one(real_arms):
    for name in ("fanuc_m10ia", "motoman_gp7"):
        assert real_arms[name].chain.signs.tolist() == [1, 1, -1, 1, 1, 1], name
        assert real_arms[name].chain.rows[2].alpha == 0.0
    for name in ("abb_irb2400", "kuka_kr6r700sixx"):
        assert real_arms[name].chain.signs.tolist() == [1] * 6, name


def test_dh_sign_jacobian_matches_finite_differences():
    """A chain with negative joint signs: the Jacobian's angular rows are the joint axes in the
    direction of positive q, and its linear rows the finite differences of the flange origin."""
    rows = (DHRow(0, 0, 0.3, 0.1, -1.0), DHRow(-np.pi / 2, 0.1, 0.0, -0.4, 1.0),
            DHRow(0, 0.5, 0.0, 0.2, -1.0), DHRow(-np.pi / 2, 0.05, 0.45, 0.0, -1.0),
            DHRow(np.pi / 2, 0, 0, 0.3, 1.0), DHRow(-np.pi / 2, 0, 0.08, -0.2, -1.0))
    ch = DHChain(rows)
    q = np.random.default_rng(3).uniform(-2, 2, size=(20, 6))
    J = ch.jacobian(q)
    h = 1e-6
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        Tp, Tm = ch.fk(q + dq), ch.fk(q - dq)
        np.testing.assert_allclose(J[:, :3, j], (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h),
                                   atol=1e-8)
        dR = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * h) @ np.swapaxes(ch.fk(q)[:, :3, :3], 1, 2)
        w = np.stack([dR[:, 2, 1], dR[:, 0, 2], dR[:, 1, 0]], axis=-1)
        np.testing.assert_allclose(J[:, 3:, j], w, atol=1e-8)
    with pytest.raises(ValueError):
        DHRow(0, 0, 0, 0, 0.5)


# ---------------------------------------------------------------------------------------------
# UR offset wrist
# ---------------------------------------------------------------------------------------------
def test_ur5e_offset_wrist_closed_form_is_complete():
    ur = robots.get("ur5e")
    assert ur.ik_solver.name == "offset_wrist"
    assert "offset wrist" in robots.ik_summary(ur)
    q = np.random.default_rng(31).uniform(ur.limits.lower, ur.limits.upper, size=(N_CONFIGS, 6))
    worst_gen, res, count = completeness(ur, q, ur.urdf.chain.fk)
    print(f"ur5e: generating joints within {worst_gen:.1e} rad, FK residual {res:.1e}, "
          f"{count.mean():.2f} solutions per pose, {np.mean(count == 8):.1%} with all 8")
    assert worst_gen < TOL and res < TOL
    assert np.mean(count == 8) > 0.3


def test_ur5e_closed_form_misses_no_solution_dls_finds():
    """All solutions where they exist: every solution DLS finds from 48 seeds is one of the
    closed-form ones (and the 8 closed-form ones are distinct where all 8 reach)."""
    ur = robots.get("ur5e")
    big = np.full(6, 2 * np.pi)
    q = np.random.default_rng(32).uniform(-np.pi, np.pi, size=(8, 6))
    T = ur.fk(q)
    sols, ok = ur.ik_branches(T)
    dls_total = 0
    for k in range(len(q)):
        found = dls.ik(ur.urdf.chain.fk_jac, T[k], -big, big, n_seeds=48, twins=False)
        dls_total += len(found)
        mine = sols[k][ok[k]]
        d = angle_gap(found[:, None, :], mine[None]).max(axis=-1).min(axis=1)
        assert d.max() < 1e-7
        if ok[k].all():
            pair = angle_gap(mine[:, None], mine[None]).max(axis=-1) + np.eye(8) * 9
            assert pair.min() > 1e-6
    assert dls_total >= 4 * len(q)


@pytest.mark.parametrize("seed", range(6))
def test_offset_wrist_solver_any_signs_and_alphas(seed):
    """The UR layout with random alpha signs, joint signs, offsets, d's and a base frame."""
    rng = np.random.default_rng(seed)
    pm = lambda: float(rng.choice([-1.0, 1.0]))  # noqa: E731
    s = [pm() for _ in range(6)]
    off = rng.uniform(-np.pi, np.pi, 6)
    rows = (DHRow(0, 0, 0.16, off[0], s[0]), DHRow(pm() * np.pi / 2, rng.uniform(0, 0.1),
                                                   0.02, off[1], s[1]),
            DHRow(0, -0.425, 0.01, off[2], s[2]), DHRow(0, -0.39, 0.13, off[3], s[3]),
            DHRow(pm() * np.pi / 2, 0, 0.1, off[4], s[4]),
            DHRow(pm() * np.pi / 2, 0, 0.1, off[5], s[5]))
    Tb = np.eye(4)
    Tb[:3, 3] = rng.uniform(-0.2, 0.2, 3)
    ch = DHChain(rows, T_base=Tb)
    assert closed_form.select(ch).name == "offset_wrist"
    q = rng.uniform(-np.pi, np.pi, size=(N_CONFIGS, 6))
    T = ch.fk(q)
    sols, ok = ik_offset_wrist.ik_all(ch, T)
    gap = angle_gap(sols, q[:, None, :]).max(axis=-1)
    assert np.where(ok, gap, np.inf).min(axis=1).max() < TOL
    assert np.abs(ch.fk(sols[ok]) - np.repeat(T[:, None], 8, axis=1)[ok]).max() < TOL


def test_offset_wrist_singularity_keeps_joint_6_from_the_reference():
    ur = robots.get("ur5e")
    q = np.array([0.4, -1.1, 1.3, -0.7, 0.0, 0.9])  # theta5 = 0: joint 6 free
    T = ur.fk(q)
    sols, ok = ur.ik_branches(T, theta4_ref=0.9)
    assert ok.any()
    assert np.abs(ur.fk(sols[ok]) - T).max() < TOL
    near = angle_gap(sols[ok], q).max(axis=-1).min()
    assert near < TOL
    assert ur.ik(T, q_ref=q)[0] == pytest.approx(q, abs=TOL)


def test_layout_refusals_name_each_solver():
    rows = tuple(DHRow(0.0, 0.1, 0.1) for _ in range(6))
    why = closed_form.reasons(DHChain(rows))
    assert set(why) == {"spherical", "offset_wrist"} and all(why.values())
    with pytest.raises(ValueError, match="spherical wrist.*offset-wrist"):
        closed_form.select(DHChain(rows))


# ---------------------------------------------------------------------------------------------
# twins and tracking
# ---------------------------------------------------------------------------------------------
def _unique_reference(q, tol=1e-9):
    keep = []
    for i in range(len(q)):
        if all(np.max(np.abs(q[i] - q[j])) > tol for j in keep):
            keep.append(i)
    return q[keep]


def test_unique_rows_is_the_first_occurrence_rule():
    rng = np.random.default_rng(5)
    for _ in range(40):
        base = rng.uniform(-3, 3, size=(rng.integers(1, 30), 6))
        q = base[rng.integers(0, len(base), size=rng.integers(1, 60))]
        q = q + rng.choice([0.0, 0.0, 6e-10, 2e-9], size=q.shape)
        assert np.array_equal(branches.unique_rows(q), _unique_reference(q))


def test_ur5e_twins_and_batched_dls_track_agree_with_the_closed_form():
    """With +-360 deg on every joint a pose has up to 8 x 64 twins; a DLS track (forced), all
    starts in one batch, follows the same joints as the closed-form track."""
    ur = robots.get("ur5e")
    q0 = np.array([0.3, -1.2, 1.4, -1.6, -1.5, 0.2])
    sols = ur.ik(ur.fk(q0), q_ref=q0)
    assert len(sols) > 64 and np.all(ur.in_range(sols))
    forced = load_robot(ur.urdf.path, force_dls=True)
    T = np.repeat(ur.fk(q0)[None], 25, axis=0)
    T[:, :3, 3] += np.linspace(0, 1, 25)[:, None] * np.array([0.03, 0.02, -0.02])
    starts = sols[:6]
    a, b = ur.track(T, starts), forced.track(T, starts)
    assert a.ok.all() and b.ok.all()
    assert np.abs(a.q - b.q).max() < 1e-8


# ---------------------------------------------------------------------------------------------
# Fanuc J2/J3 coupling
# ---------------------------------------------------------------------------------------------
def test_fanuc_controller_joints_round_trip_and_keep_the_forearm_level(real_arms):
    """J3_ctrl = J3 - J2 on the ros-industrial Fanuc (its J3 axis against J2's, the driver's
    J23_factor = 1); round trip exact; with J3_ctrl held, moving J2 leaves the forearm's
    orientation in the arm plane unchanged (what Fanuc's J3 measures)."""
    arm = real_arms["fanuc_m10ia"]
    m = controller_joints.mapping(arm, "fanuc")
    assert controller_joints.fanuc_factor(arm) == -1.0
    q = np.random.default_rng(41).uniform(arm.limits.lower, arm.limits.upper, size=(500, 6))
    qc = m.to_controller(q)
    np.testing.assert_allclose(qc[:, 2], q[:, 2] - q[:, 1], atol=1e-15)
    np.testing.assert_array_equal(qc[:, [0, 1, 3, 4, 5]], q[:, [0, 1, 3, 4, 5]])
    assert np.abs(m.from_controller(qc) - q).max() < 1e-14
    # forearm (link 3) orientation with J1 = 0: constant while J2 moves at fixed J3_ctrl
    ctrl = np.zeros((40, 6))
    ctrl[:, 1] = np.linspace(-1.0, 1.5, 40)
    ctrl[:, 2] = 0.3
    R3 = arm.urdf.chain.frames(m.from_controller(ctrl))[:, 2, :3, :3]
    assert np.abs(R3 - R3[0]).max() < 1e-14
    # the model's own J3 does not do that
    R3m = arm.urdf.chain.frames(ctrl)[:, 2, :3, :3]
    assert np.abs(R3m - R3m[0]).max() > 0.5
    # a model whose J3 axis points along J2 (the DH view): J3_ctrl = J3 + J2
    abb = real_arms["abb_irb2400"]
    assert controller_joints.fanuc_factor(abb) == 1.0
    qa = controller_joints.mapping(abb, "fanuc").to_controller(q)
    np.testing.assert_allclose(qa[:, 2], q[:, 2] + q[:, 1], atol=1e-15)
    ident = controller_joints.mapping(arm)
    np.testing.assert_array_equal(ident.to_controller(q), q)
    with pytest.raises(KeyError, match="known"):
        controller_joints.mapping(arm, "nosuch")


def test_ur5e_seam2_scene_plans_to_its_reason(tmp_path):
    """The seam-2 scene with the UR5e on both sides (base frames given: the calibration record is
    the Table-1 arms'): the spot is beyond the UR5e's reach, and planning says so (r1, reach)
    instead of running for minutes."""
    from dualweld_sim import scene
    from dualweld_sim.cells.zhang2012.planner import plan_pass

    text = (Path(__file__).resolve().parents[1] / "scenes" / "zhang2012_seam2.toml").read_text()
    lines = []
    for line in text.splitlines():
        if line.startswith("calibration ="):
            line = 'T_R1_R2_xyz_mm = [1700.0, 1650.0, 0.0]\nT_R1_R2_rpy_deg = [0.0, 0.0, -90.0]'
        elif line.startswith(("tool1_mm", "tool2_mm")):
            continue
        lines.append(line.replace('model = "zhang2012_arm"', 'model = "ur5e"'))
    path = tmp_path / "ur5e_seam2.toml"
    path.write_text("\n".join(lines) + "\n")
    task = scene.load(path)
    assert task.robot_model == "ur5e"
    plan = plan_pass(task, robots.get("ur5e"))
    f = plan.failure
    assert f is not None and (f.robot, f.segment, f.cause, f.time) == ("r1", "approach", "reach",
                                                                      0.0)
    assert "[1000.0, 600.0, 300.0] mm" in f.detail


def test_rounded_pi_half_urdf_keeps_the_closed_form_and_the_urdf_arms_solutions(tmp_path):
    """ur_description writes pi/2 as 1.570796327 (2e-10 off): the DH description is snapped
    onto the layout (within 1e-9) and each closed-form solution is polished on the URDF chain,
    so the solutions are the URDF arm's: generating joints within 1e-9 rad, FK residual ~1e-15."""
    from dualweld_sim import resources

    text = resources.model_file("ur5e/ur5e.urdf").read_text()
    path = tmp_path / "ur5e_rounded.urdf"
    path.write_text(text.replace("1.5707963267948966", "1.570796327"))
    arm = load_robot(path)
    assert isinstance(arm, UrdfArm) and arm.ik_solver.name == "offset_wrist"
    assert 1e-11 < max(arm.urdf.dh_error) < 1e-9   # the DH arm is not exactly the URDF's
    q = np.random.default_rng(33).uniform(arm.limits.lower, arm.limits.upper, size=(300, 6))
    worst_gen, res, _ = completeness(arm, q, arm.urdf.chain.fk)
    assert worst_gen < TOL and res < 1e-13
