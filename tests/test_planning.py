"""Seams, time laws and the coordinated pass plan of the bent-pipe cell (no MuJoCo here)."""
from __future__ import annotations

import numpy as np
import pytest

from dualweld_sim import robots, scene
from dualweld_sim import transforms as tf
from dualweld_sim.planning.timing import (line_move, line_profile, quintic_duration,
                                          quintic_move, round_up, weld_profile)
from dualweld_sim.cells.zhang2012.planner import plan_pass
from dualweld_sim.seams import MitreOvalSeam, resample_arclength


def test_mitre_seam_lies_on_both_cylinders_and_normal_bisects():
    R, d, m, a = 0.3, 0.2, np.deg2rad(45), np.deg2rad(15)
    seam = MitreOvalSeam("s", R, d, m, a, (0.0, 2 * np.pi))
    phi = np.linspace(0, 2 * np.pi, 73)
    p = seam.point(phi)
    n = seam.normal(phi)
    e_r = np.array([np.cos(m), np.sin(m), 0])
    e_m = np.array([-np.sin(m), np.cos(m), 0])
    c = R / np.cos(a) * e_r                   # where the two section axes cross the mitre plane
    normals = []
    for sgn in (1, -1):
        axis = -np.sin(a) * e_r + sgn * np.cos(a) * e_m   # the two sections' axis directions
        v = p - c
        radial = v - (v @ axis)[:, None] * axis
        assert np.allclose(np.linalg.norm(radial, axis=1), d / 2, atol=1e-12)  # on the cylinder
        normals.append(radial / np.linalg.norm(radial, axis=1, keepdims=True))
    bis = normals[0] + normals[1]
    bis /= np.linalg.norm(bis, axis=1, keepdims=True)
    assert np.allclose(n, bis, atol=1e-12)
    assert np.allclose(p @ e_m, 0.0, atol=1e-15)   # in the mitre plane


def test_arclength_resampling_is_uniform():
    seam = MitreOvalSeam("s", 0.3, 0.2, np.deg2rad(45), np.deg2rad(15))
    f = resample_arclength(seam, spacing=0.002)
    steps = np.linalg.norm(np.diff(f.p, axis=0), axis=1)
    assert np.allclose(steps, steps.mean(), rtol=1e-4)
    # half an ellipse with semi-axes d/(2 cos a) and d/2 (Ramanujan's perimeter / 2)
    A, B = 0.1 / np.cos(np.deg2rad(15)), 0.1
    h = ((A - B) / (A + B)) ** 2
    half = np.pi * (A + B) * (1 + 3 * h / (10 + np.sqrt(4 - 3 * h))) / 2
    assert f.length == pytest.approx(half, rel=1e-8)
    assert np.allclose(np.sum(f.t * f.n, axis=1), 0, atol=1e-12)


def test_weld_profile_is_c2_rest_to_rest_with_constant_middle():
    dt = 0.01
    w = weld_profile(0.32, 0.016, 1.0, dt)
    assert w.s[0] == 0 and w.s[-1] == pytest.approx(0.32, abs=1e-12)
    v = np.gradient(w.s, dt)
    a = np.gradient(v, dt)
    assert abs(v[0]) < 1e-6 and abs(v[-1]) < 1e-6
    mid = (w.t > w.constant_from + dt) & (w.t < w.constant_to - dt)
    assert np.allclose(v[mid], 0.016, rtol=1e-6)
    assert np.max(np.abs(np.diff(a))) < 1e-3      # no acceleration jump anywhere
    assert np.allclose(np.diff(w.t), dt)


def test_quintic_duration_respects_limits():
    dq = np.array([1.0, -0.5, 0.2])
    vmax, amax = np.array([1.0, 1.0, 1.0]), np.array([2.0, 2.0, 2.0])
    T = quintic_duration(dq, vmax, amax)
    t = np.linspace(0, T, 2001)
    q = quintic_move(np.zeros(3), dq, t, T)
    v = np.gradient(q, t, axis=0)
    acc = np.gradient(v, t, axis=0)
    assert np.all(np.abs(v).max(0) <= vmax * (1 + 1e-3))
    assert np.all(np.abs(acc).max(0) <= amax * (1 + 1e-2))
    assert np.max(np.abs(v).max(0) / vmax) > 0.99 or np.max(np.abs(acc).max(0) / amax) > 0.98


def test_line_move_is_the_straight_line_within_speed_accel_and_jerk():
    """The air move stays on the joint-space line (the probed path), starts and stops at rest
    with continuous acceleration, and keeps every joint within its speed, acceleration and
    jerk limit (finite differences); one joint reaches its limit."""
    dt = 0.01
    q0, q1 = np.array([0.3, -0.2, 1.0, 0.0]), np.array([1.5, 0.4, -0.5, 2.0])
    vmax, amax = np.array([1.0, 2.0, 1.5, 3.0]), np.array([2.0, 3.0, 2.0, 5.0])
    jmax = 20.0 * amax
    q = line_move(q0, q1, vmax, amax, jmax, dt)
    assert np.array_equal(q[0], q0) and np.array_equal(q[-1], q1)
    s = (q - q0) @ (q1 - q0) / np.dot(q1 - q0, q1 - q0)
    assert np.abs(q - (q0 + s[:, None] * (q1 - q0))).max() < 1e-12   # on the line
    assert np.all(np.diff(s) >= -1e-15)                                # never backwards
    v = np.diff(q, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    j = np.diff(a, axis=0) / dt
    assert np.all(np.abs(v).max(0) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(a).max(0) <= amax * (1 + 1e-6))
    assert np.all(np.abs(j).max(0) <= jmax * (1 + 1e-6))
    assert np.max(np.abs(v).max(0) / vmax) > 0.99
    prof = line_profile(q1 - q0, vmax, amax, jmax, dt)
    assert prof.sd[0] == prof.sd[-1] == prof.sdd[0] == prof.sdd[-1] == 0.0
    smax = np.min(jmax / np.abs(q1 - q0))
    assert np.abs(np.diff(prof.sdd)).max() <= smax * dt * (1 + 1e-9)  # no acceleration jump
    assert line_move(q0, q0, vmax, amax, jmax, dt) is None


def test_line_move_duration_is_the_jerk_limited_optimum():
    """A long move that reaches its speed: T = d/v + v/a + a/j (unwinding a joint by 360 deg
    at 90 deg/s, 400 deg/s^2, 8000 deg/s^3: 4 + 0.225 + 0.05 = 4.275 s, 4.28 s on the 10 ms
    grid), against the quintic's 1.875 d / v = 7.5 s."""
    r = np.deg2rad
    d = np.zeros(6)
    d[5] = r(360.0)
    vmax, amax = np.full(6, r(90.0)), np.full(6, r(400.0))
    prof = line_profile(d, vmax, amax, 20.0 * amax, 0.01)
    assert prof.duration == pytest.approx(4.28, abs=1e-9)
    assert quintic_duration(d, vmax, amax) == pytest.approx(7.5)
    # a short move (30 deg): 1/3 s at speed, 0.225 s of acceleration, 0.05 s of jerk ramps,
    # 0.6083 s, 0.61 s on the grid; the quintic max(1.875 d / v, sqrt(5.77 d / a)) = 0.658 s,
    # 0.66 s. Below ~5.3 a / (j/a)^2 rad (5 deg here) the quintic, with no jerk limit, is faster
    short = np.full(6, r(30.0))
    T = line_profile(short, vmax, amax, 20.0 * amax, 0.01).duration
    assert T == pytest.approx(0.61, abs=1e-9)
    assert round_up(quintic_duration(short, vmax, amax), 0.01) == pytest.approx(0.66)


@pytest.fixture(scope="module")
def seam2():
    sc = scene.load()
    arm = robots.get(sc.robot_model)
    return sc, arm, plan_pass(sc, arm)


def test_seam2_plan_keeps_the_torch_on_the_seam_downhand(seam2):
    sc, arm, plan = seam2
    assert plan.failure is None
    w = plan.weld_index >= 0
    q1, q2 = plan.q[w, :6], plan.q[w, 6:]
    T_R1_T1 = arm.fk(q1) @ sc.T_E1_T1
    T_u = sc.T_R1_R2 @ arm.fk(q2) @ sc.T_E2_T2 @ sc.T_T2_u
    idx = plan.weld_index[w]
    p = np.einsum("nij,nj->ni", T_u[:, :3, :3], plan.seam_p[idx]) + T_u[:, :3, 3]
    assert np.abs(T_R1_T1[:, :3, 3] - p).max() < 1e-9           # planned deviation < 1 nm
    n = np.einsum("nij,nj->ni", T_u[:, :3, :3], plan.seam_n[idx])
    assert np.rad2deg(tf.angle_between(n, [0, 0, 1])).max() < 1e-7  # downhand
    # the whole seam is welded: both arcs, every point once
    assert len(plan.seam_p) == w.sum()
    length = np.sum(np.linalg.norm(np.diff(plan.seam_p, axis=0), axis=1))
    assert length == pytest.approx(2 * 0.31972, rel=2e-3)


def test_seam2_plan_is_smooth_within_limits_and_at_rest(seam2):
    sc, arm, plan = seam2
    dt = sc.motion.dt
    qd = np.gradient(plan.q, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    vmax = np.tile(arm.limits.max_speed, 2)
    assert np.abs(qd).max(0).max() > 0
    assert np.all(np.abs(qd).max(0) <= vmax)
    # at rest at both ends: the first step of a quintic is ~ 10 (dt/T)^3 dq, that of a
    # jerk-limited air move from rest at most jmax dt^3 / 6 (s = j t^3 / 6)
    jstep = np.tile(sc.motion.max_jerk, 2) * dt ** 2 / 6.0
    assert np.all(np.abs(qd[0]) <= np.maximum(jstep * (1 + 1e-6), 1e-4))
    assert np.all(np.abs(qd[-1]) <= np.maximum(jstep * (1 + 1e-6), 1e-4))
    assert np.all(np.abs(qdd).max(0) <= np.tile(sc.motion.max_accel, 2) * 1.01)
    # no branch jump or wrap: every step is small
    assert np.abs(np.diff(plan.q, axis=0)).max() < np.deg2rad(1.0)
    assert np.all(arm.in_range(plan.q[:, :6])) and np.all(arm.in_range(plan.q[:, 6:]))
    names = [s.name for s in plan.segments]
    assert names.count("weld_arc1") == 1 and names.count("weld_arc2") == 1
    for s in plan.segments:
        if s.welding:
            v = np.linalg.norm(np.gradient(plan.seam_p[plan.weld_index[s.i0:s.i1 + 1]], dt,
                                           axis=0), axis=1)
            assert np.median(v) == pytest.approx(sc.weld.speed, rel=1e-4)
