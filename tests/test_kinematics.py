"""Kinematics of the Table-1 arm: FK, Jacobian, exact IK (round trip, completeness), branches."""
from __future__ import annotations

import numpy as np
import pytest

from dualweld_sim import robots
from dualweld_sim.kinematics.dh import DHChain, DHConvention, DHRow


@pytest.fixture(scope="module")
def arm():
    return robots.get("zhang2012_arm")


def random_q(arm, n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(arm.limits.lower, arm.limits.upper, size=(n, arm.n))


def test_fk_is_batched_and_matches_single(arm):
    q = random_q(arm, 50)
    T = arm.fk(q)
    assert T.shape == (50, 4, 4)
    assert np.allclose(arm.fk(q.reshape(5, 10, 6)).reshape(50, 4, 4), T)
    for i in range(0, 50, 7):
        assert np.allclose(arm.fk(q[i]), T[i], atol=1e-15)
    R = T[:, :3, :3]
    assert np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)


def test_fk_home_pose_matches_table1_geometry(arm):
    # q = 0: wrist centre at x = a1 + a2 + a3 = 1.156 m, z = -d4 = -1.1 m (Craig's PUMA frames)
    T = arm.fk(np.zeros(6))
    assert np.allclose(T[:3, 3], [0.25 + 0.875 + 0.031, 0.0, -1.1], atol=1e-12)


def test_standard_and_modified_dh_agree_on_an_equivalent_chain():
    # a planar 2R arm written in both conventions
    std = DHChain((DHRow(0, 0.5, 0), DHRow(0, 0.3, 0)), DHConvention.STANDARD)
    mod = DHChain((DHRow(0, 0, 0), DHRow(0, 0.5, 0)), DHConvention.MODIFIED,
                  T_flange=np.array([[1, 0, 0, 0.3], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
    q = np.random.default_rng(1).uniform(-3, 3, size=(20, 2))
    assert np.allclose(std.fk(q), mod.fk(q), atol=1e-14)


@pytest.mark.parametrize("convention", [DHConvention.MODIFIED, DHConvention.STANDARD])
def test_jacobian_matches_finite_differences(arm, convention):
    chain = arm.chain if convention is DHConvention.MODIFIED else DHChain(
        (DHRow(-np.pi / 2, 0.16, 0.4), DHRow(0, 0.615, 0), DHRow(-np.pi / 2, 0.125, 0),
         DHRow(np.pi / 2, 0, 0.65), DHRow(-np.pi / 2, 0, 0), DHRow(0, 0, 0.475)),
        DHConvention.STANDARD)
    tool = np.array([0.01, -0.02, 0.3])
    q = random_q(arm, 10, seed=2)
    J = chain.jacobian(q, tool)
    h = 1e-6
    for k in range(6):
        dq = np.zeros(6)
        dq[k] = h
        Tp, Tm = chain.fk(q + dq), chain.fk(q - dq)
        pp = Tp[:, :3, 3] + Tp[:, :3, :3] @ tool
        pm = Tm[:, :3, 3] + Tm[:, :3, :3] @ tool
        assert np.allclose(J[:, :3, k], (pp - pm) / (2 * h), atol=1e-8)
        dR = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * h) @ np.swapaxes(chain.fk(q)[:, :3, :3], 1, 2)
        w = np.stack([dR[:, 2, 1], dR[:, 0, 2], dR[:, 1, 0]], axis=-1)
        assert np.allclose(J[:, 3:, k], w, atol=1e-8)


def test_ik_round_trip_all_branches(arm):
    q = random_q(arm, 5000, seed=3)
    T = arm.fk(q)
    sol, reach = arm.ik_branches(T)
    assert sol.shape == (5000, 8, 6)
    assert not np.any(np.isnan(sol))
    err = np.abs(arm.fk(sol) - T[:, None]).max(axis=(-1, -2))
    assert err[reach].max() < 1e-9
    assert reach.sum() > 5000  # several branches per pose


def test_ik_is_complete(arm):
    q = random_q(arm, 1500, seed=4)
    T = arm.fk(q)
    for i in range(len(q)):
        sols = arm.ik(T[i])
        assert len(sols) > 0
        assert np.all(arm.in_range(sols))
        assert np.abs(arm.fk(sols) - T[i]).max() < 1e-9
        assert np.min(np.abs(sols - q[i]).max(axis=1)) < 1e-8, f"q={q[i]} missing"


def test_ik_includes_2pi_twins_and_sorts_by_reference(arm):
    q = np.deg2rad([10.0, -30.0, 40.0, 200.0, 30.0, -300.0])  # joints 4 and 6 beyond +-180
    sols = arm.ik(arm.fk(q), q_ref=q)
    assert np.allclose(sols[0], q, atol=1e-9)
    # joint 4 reaches the pose at 200 and -160 deg, joint 6 at -300 and 60 deg
    j4 = np.rad2deg(sols[:, 3])
    assert np.any(np.isclose(j4, 200.0)) and np.any(np.isclose(j4, -160.0))
    j6 = np.rad2deg(sols[:, 5])
    assert np.any(np.isclose(j6, -300.0)) and np.any(np.isclose(j6, 60.0))
    w = arm.weights
    d = np.sum(w * np.abs(sols - q), axis=1)
    assert np.all(np.diff(d) >= -1e-12)


@pytest.mark.parametrize("q", [
    [0.3, -0.5, 0.8, 0.7, 0.0, -0.2],          # wrist singular (theta5 = 0)
    [0.3, -0.5, 0.8, 0.7, 1e-14, -0.2],        # numerically singular wrist
    [0.0, 0.0, -np.arctan2(1.1, 0.031) + np.pi / 2, 0.0, 0.5, 0.0],  # elbow stretched
])
def test_ik_at_singularities_returns_valid_solutions(arm, q):
    q = np.asarray(q)
    T = arm.fk(q)
    sols = arm.ik(T, q_ref=q)
    assert len(sols) > 0 and not np.any(np.isnan(sols))
    assert np.abs(arm.fk(sols) - T).max() < 1e-9
    assert np.abs(sols[0] - q).max() < 1e-6


def test_ik_at_shoulder_singularity_is_finite(arm):
    # wrist centre on the joint-1 axis: any theta1 works; the solver returns finite valid ones
    a1, a2, a3, d4 = 0.25, 0.875, 0.031, 1.1
    # choose theta2, theta3 so the planar wrist offset is -a1 (x1 = 0)
    th3 = 0.4
    wx, wy = a2 + a3 * np.cos(th3) - d4 * np.sin(th3), a3 * np.sin(th3) + d4 * np.cos(th3)
    th2 = np.arccos(-a1 / np.hypot(wx, wy)) - np.arctan2(wy, wx)
    q = np.array([0.0, th2, th3, 0.3, 0.6, 0.2])
    T = arm.fk(q)
    assert np.hypot(*T[:2, 3]) < 1e-9
    sol, reach = arm.ik_branches(T)
    assert np.all(np.isfinite(sol))
    assert np.abs(arm.fk(sol[reach]) - T).max() < 1e-9


def test_unreachable_pose_gives_no_solution(arm):
    T = np.eye(4)
    T[:3, 3] = [5.0, 0.0, 0.0]
    assert arm.ik(T).shape == (0, 6)


def test_track_follows_theta4_through_180_without_wrapping(arm):
    # joint 4 sweeps from 150 to 260 deg: atan2 alone would jump by 360 deg at 180
    N = 200
    q = np.tile(np.deg2rad([20.0, -40.0, 30.0, 0.0, 40.0, 10.0]), (N, 1))
    q[:, 3] = np.deg2rad(np.linspace(150.0, 260.0, N))
    res = arm.track(arm.fk(q), q[0])
    assert np.all(res.ok)
    assert np.allclose(res.q, q, atol=1e-9)
    assert res.max_step.max() < np.deg2rad(1.0)
    assert len(set(res.branch.tolist())) == 1


def test_track_through_wrist_singularity_keeps_continuity(arm):
    N = 301
    q = np.tile(np.deg2rad([20.0, -40.0, 30.0, 35.0, 0.0, 10.0]), (N, 1))
    q[:, 4] = np.deg2rad(np.linspace(-20.0, 20.0, N))  # theta5 crosses 0 exactly at N // 2
    res = arm.track(arm.fk(q), q[0])
    assert np.all(res.ok)
    assert np.abs(res.q - q).max() < 1e-6
    assert res.max_step.max() < np.deg2rad(0.5)


def test_robot_registry_lists_names_on_unknown():
    from dualweld_sim.errors import InputError
    with pytest.raises(InputError, match="zhang2012_arm"):
        robots.get("no_such_robot")
