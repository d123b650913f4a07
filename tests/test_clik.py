"""CLIK of the FD-V8 + positioner on the helix of eq. (14): the paper's law and ours."""
from __future__ import annotations

import numpy as np
import pytest

from dualweld_sim.kinematics.clik.chain import RedundantChain
from dualweld_sim.kinematics.clik.converge import ClikNotConverged, converge
from dualweld_sim.kinematics.clik.fast_step import fast_step, target_floats
from dualweld_sim.kinematics.clik.follow import follow
from dualweld_sim.kinematics.clik.newton import dls, newton_step
from dualweld_sim.kinematics.clik.options import OurLawOptions
from dualweld_sim.kinematics.clik.our_law import our_law
from dualweld_sim.kinematics.clik.paper_law import paper_law
from dualweld_sim.kinematics.clik.results import downhand_deviation
from dualweld_sim.kinematics.clik.start import solve_start
from dualweld_sim.kinematics.clik.targets import TaskTargets, helix_targets, torch_axis_frame
from dualweld_sim.robots import fdv8
from dualweld_sim.seams.base import resample_arclength
from dualweld_sim.seams.helix import Helix

HELIX = Helix()


@pytest.fixture(scope="module")
def cell():
    return fdv8.make_cell()


@pytest.fixture(scope="module")
def q0(cell):
    return solve_start(cell, HELIX)


@pytest.fixture(scope="module")
def ours(cell, q0):
    return our_law(cell, HELIX, dt=0.01, q0=q0)


@pytest.fixture(scope="module")
def paper(cell, q0):
    return paper_law(cell, q0, HELIX, kp=100.0, dt=1e-3)


# --- the path and the set torch direction ------------------------------------------------------
def test_helix_is_eq14_and_its_frame_is_orthonormal():
    t = np.linspace(0.0, 8.0, 33)
    p = HELIX.position(t)
    assert np.allclose(p[:, 0], 0.02 * t + 0.01)
    assert np.allclose(p[:, 1], 0.3 * np.sin(np.pi * t / 2))
    assert np.allclose(p[:, 2], 0.3 * np.cos(np.pi * t / 2))
    h = 1e-6
    assert np.allclose(HELIX.velocity(t), (HELIX.position(t + h) - HELIX.position(t - h)) / (2 * h),
                       atol=1e-8)
    S = HELIX.seam_frame(t)
    assert np.allclose(np.swapaxes(S, 1, 2) @ S, np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(S), 1.0)
    # the normal is the cylinder's outward radial direction (0, y, z) / r
    assert np.allclose(S[:, :, 1], np.c_[np.zeros_like(t), p[:, 1:]] / 0.3)


def test_helix_is_a_seam_over_its_time():
    u0, u1 = HELIX.u_range
    assert (u0, u1, HELIX.name) == (0.0, 8.0, "helix")
    u = np.linspace(u0, u1, 17)
    assert np.array_equal(HELIX.point(u), HELIX.position(u))
    assert np.array_equal(HELIX.normal(u), HELIX.seam_frame(u)[..., 1])
    # arc length of eq. (14): duration * sqrt(feed^2 + (r omega)^2)
    length = 8.0 * np.hypot(0.02, 0.3 * np.pi / 2)
    fr = resample_arclength(HELIX, spacing=0.01)
    assert abs(fr.length - length) < 1e-7  # the resampler measures chords of 20001 points
    assert np.allclose(fr.n, HELIX.normal(fr.s / length * 8.0), atol=1e-9)


@pytest.mark.parametrize("positioner", fdv8.POSITIONERS)
def test_fdv8_cells_are_redundant_chains(positioner):
    c = fdv8.make_cell(positioner=positioner)
    assert isinstance(c, RedundantChain)
    assert (c.n, c.n_robot) == (6 + (1 if positioner == "rotary_1axis" else 2), 6)


def test_torch_axis_frame_angles():
    t = np.linspace(0.0, 8.0, 9)
    S = HELIX.seam_frame(t)
    tan, nrm, bn = S[..., 0], S[..., 1], S[..., 2]
    F0 = torch_axis_frame(HELIX, t)
    assert np.allclose(F0[..., 2], -nrm)
    assert np.allclose(np.linalg.det(F0), 1.0)
    trav, work = np.deg2rad(12.0), np.deg2rad(7.0)
    a = torch_axis_frame(HELIX, t, travel_angle=trav)[..., 2]
    assert np.allclose(np.sum(a * tan, -1), np.sin(trav))  # positive travel: leans ahead
    a = torch_axis_frame(HELIX, t, work_angle=work)[..., 2]
    assert np.allclose(np.sum(a * bn, -1), -np.sin(work))


# --- start -------------------------------------------------------------------------------------
def test_start_is_on_the_path_downhand_and_in_range(cell, q0):
    T = cell.fk_tool_in_work(q0)
    assert np.linalg.norm(T[:3, 3] - HELIX.position(0.0)) < 1e-9
    assert np.allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)  # torch down the normal (0,0,1)
    assert downhand_deviation(cell, HELIX, np.array([0.0]), q0[None])[0] < 1e-6
    assert cell.in_range(q0)


# --- the paper's law ---------------------------------------------------------------------------
def test_paper_law_error_is_of_the_papers_order(paper):
    err = paper.max_path_error
    print(f"\npaper law eq. (13), Euler 1 ms, Kp = 100: max path error {err:.3e} m "
          f"({paper.run_time:.2f} s)")
    assert paper.t[-1] == pytest.approx(8.0) and len(paper.t) == 8001
    assert paper.path_error[0] < 1e-9  # started on the path
    # the paper: "0.8 x 10^-3" in the text and "smaller than 0.001 mm" in the conclusion. Read in
    # mm the two agree (0.8e-6 m); we land within a factor 5 of that reading ...
    assert 0.8e-6 / 5 < err < 0.8e-6 * 5
    # ... while 0.8e-3 m (the text's unit) is out of reach of this law at Kp = 100 (docs/fdv8.md)
    assert err < 0.8e-3 / 100
    # and it is the Euler error of a law whose continuous solution stays on the path:
    # about dt r omega^2 / (2 Kp) for the helix's centripetal acceleration r omega^2
    predicted = 1e-3 * 0.3 * (np.pi / 2) ** 2 / (2 * 100.0)
    assert 0.5 < err / predicted < 1.2


def test_paper_law_error_is_first_order_in_the_step(cell, q0, paper):
    coarse = paper_law(cell, q0, HELIX, kp=100.0, dt=2e-3)
    assert coarse.max_path_error / paper.max_path_error == pytest.approx(2.0, rel=0.05)


def test_paper_law_leaves_torch_axis_and_downhand_free(paper):
    # position only: nothing holds the torch axis or the seam orientation (recorded, not a goal)
    assert paper.max_axis_error > np.deg2rad(30.0)
    assert paper.max_downhand_deviation > np.deg2rad(30.0)


# --- our law -----------------------------------------------------------------------------------
def test_our_law_meets_the_targets(cell, ours):
    s = ours.summary()
    print("\nour law, 10 ms samples:", {k: s[k] for k in (
        "max_path_error_m", "max_axis_error_deg", "max_downhand_deviation_deg",
        "max_speed_ratio", "max_iterations", "run_time_s")})
    assert ours.q.shape == (801, 7) and ours.path_error.shape == (801,)
    assert ours.max_path_error <= 1e-6
    assert np.rad2deg(ours.max_axis_error) <= 0.01
    assert np.rad2deg(ours.max_downhand_deviation) <= 0.5
    assert np.all(ours.in_range)
    # speeds from finite differences of the converged samples at the 10 ms sampling step
    qdot = np.diff(ours.q, axis=0) / ours.dt
    assert np.all(np.abs(qdot) <= cell.max_speed)
    assert np.all(ours.speed_ratio <= 1.0)
    # the positioner carries the helix: it turns 4 times (eq. (14): 8 s at pi/2 rad/s)
    assert abs(ours.q[-1, 6] - ours.q[0, 6]) == pytest.approx(4 * np.pi, abs=1e-6)


def test_our_law_between_samples(ours):
    # joints interpolated linearly between 10 ms samples stay within 1 micrometre of the path
    assert ours.midpoint_path_error.max() < 1e-6


def test_our_law_null_space_motion_is_smooth(ours):
    qdd = np.diff(ours.q, 2, axis=0) / ours.dt ** 2
    assert np.abs(qdd[:, :6]).max() < 0.1  # rad/s^2: the robot stays nearly still
    assert np.abs(qdd[:, 6]).max() < 1e-6  # the table turns at a constant rate


def test_our_law_with_work_and_travel_angles(cell):
    work, travel = np.deg2rad(10.0), np.deg2rad(-15.0)
    res = our_law(cell, HELIX, dt=0.02, work_angle=work, travel_angle=travel)
    assert res.max_path_error <= 1e-6
    assert np.rad2deg(res.max_axis_error) <= 0.01
    assert np.rad2deg(res.max_downhand_deviation) <= 0.5
    assert np.all(res.in_range) and np.all(res.speed_ratio <= 1.0)


def test_newton_error_decreases_every_iteration_and_iterations_are_bounded(ours):
    opts = OurLawOptions()
    assert ours.iterations.max() <= 5 < opts.max_iter
    for row in ours.residuals:
        r = row[~np.isnan(row)]
        assert np.all(np.diff(r) < 0), r
        assert r[-1] < opts.tol_pos


def test_step_independence(cell, q0, ours):
    coarse = our_law(cell, HELIX, dt=0.025, q0=q0)
    assert ours.max_path_error <= 1e-6 and coarse.max_path_error <= 1e-6
    # the null-space motion is a velocity, so the joint paths agree too (common times)
    assert np.allclose(coarse.t[::2], ours.t[::5])
    assert np.abs(coarse.q[::2] - ours.q[::5]).max() < 1e-4


def test_non_convergence_raises_with_evidence(cell, q0):
    with pytest.raises(ClikNotConverged, match="did not converge") as info:
        our_law(cell, HELIX, dt=0.01, q0=q0, opts=OurLawOptions(max_iter=1))
    exc = info.value
    assert exc.sample == 1 and exc.t == pytest.approx(0.01)
    assert exc.best_q.shape == (7,) and exc.residual > 1e-9
    assert len(exc.history) == 2 and exc.history[1] < exc.history[0]
    assert np.allclose(exc.target, HELIX.position(0.01))


def test_adaptive_damping_only_near_singularity():
    opts = OurLawOptions()
    rng = np.random.default_rng(0)
    J = rng.normal(size=(5, 7))
    assert np.allclose(dls(J, opts), np.linalg.pinv(J))  # well conditioned: no damping
    Js = J.copy()
    Js[4] = Js[3]  # rank 4
    P = dls(Js, opts)
    assert np.all(np.isfinite(P))
    assert np.abs(P).max() < 1.0 / opts.lambda_max  # bounded by the damping


# --- the fast paths against the straightforward numpy code (issue 6) ---------------------------
@pytest.fixture(scope="module", params=["rotary_1axis", "tilt_rotate_2axis"])
def any_cell(request):
    return fdv8.make_cell(positioner=request.param)


def test_single_pose_kernel_matches_the_batched_chains(any_cell):
    c = any_cell
    Q = np.random.default_rng(11).uniform(c.lower, c.upper, size=(100, c.n))
    ref = c.tool_in_work(Q)  # batched: DHChain.frames, numpy
    W, Tt = c.fk_work(Q), c.fk_tool(Q)
    axes, _ = c.positioner_axes(Q)
    for k, q in enumerate(Q):
        s = c.tool_in_work(q)  # one pose: RedundantCell.pose_one on floats
        assert np.abs(s.T - ref.T[k]).max() < 1e-12
        assert np.abs(s.J - ref.J[k]).max() < 1e-12
        assert np.abs(c.fk_work(q) - W[k]).max() < 1e-12
        assert np.abs(c.fk_tool_in_work(q) - np.linalg.inv(W[k]) @ Tt[k]).max() < 1e-12
        assert np.abs(np.array(c.pose_one(q).pos_axes_B) - axes[k]).max() < 1e-12


def _near_targets(c, q, rng, n_w=None):
    """Targets a little off the pose at q: tip 2 cm away, axis 3 deg off, any seam normal."""
    T = c.fk_tool_in_work(q)
    a = T[:3, 2]
    a_set = a + 0.05 * rng.normal(size=3)
    a_set /= np.linalg.norm(a_set)
    u1 = np.cross(a_set, rng.normal(size=3))
    u1 /= np.linalg.norm(u1)
    F = np.stack([u1, np.cross(a_set, u1), a_set], axis=-1)
    if n_w is None:
        n_w = rng.normal(size=3)
        n_w /= np.linalg.norm(n_w)
    return TaskTargets(p=T[:3, 3] + 0.02 * rng.normal(size=3), F=F, n=np.asarray(n_w))


def test_fast_step_matches_the_svd_reference(any_cell):
    """_fast_step (floats, Cholesky, closed-form secondary) vs _newton_step (numpy, SVD), with
    and without the null-space displacement, wherever the 5-D task is undamped; the 2-axis
    cell also with the seam normal along the turntable axis (secondary task damped)."""
    c, opts = any_cell, OurLawOptions()
    rng = np.random.default_rng(12)
    compared = damped = 0
    for i in range(300):
        q = rng.uniform(c.lower, c.upper)
        n_w = [0.0, 0.0, 1.0] if (c.positioner.n == 2 and i % 3 == 0) else None
        tg = _near_targets(c, q, rng, n_w)
        null = 0.01 * rng.normal(size=c.n)
        for nv in (None, null):
            fast = fast_step(c, c.pose_one(q), target_floats(tg), opts,
                             None if nv is None else nv.tolist())
            if fast is None:
                damped += 1
                continue
            ref = newton_step(c, q, tg, opts, nv, 1.0).dq
            assert np.abs(np.array(fast) - ref).max() < 1e-12 * max(1.0, np.abs(ref).max())
            compared += 1
    assert compared > 400 and damped > 0


def test_damped_samples_take_the_svd_path():
    c = fdv8.make_cell()
    opts = OurLawOptions(sigma_min=10.0)  # every configuration "near singular"
    rng = np.random.default_rng(13)
    q = rng.uniform(c.lower, c.upper) * 0.5
    tg = _near_targets(c, q, rng)
    assert fast_step(c, c.pose_one(q), target_floats(tg), opts, None) is None
    qc, it, hist = converge(c, q, tg, opts, None, 0.0, 0.0, 0)
    qr = q  # the same iterations on the reference step alone
    for _ in range(it):
        qr = qr + newton_step(c, qr, tg, opts, None, 0.0).dq
    assert np.abs(qc - qr).max() < 1e-12
    assert hist[-1] < opts.tol_pos


def test_extrapolated_guesses_keep_the_law(cell, q0, ours):
    """Prediction from the last converged samples: one Newton step per sample, same law as
    starting each sample from the previous one (3 iterations), to the step's discretisation."""
    plain = our_law(cell, HELIX, dt=0.01, q0=q0, opts=OurLawOptions(extrapolation=0))
    assert np.all(plain.iterations[1:] == 3)
    assert np.all(ours.iterations[3:] == 1) and ours.iterations.max() <= 3
    assert np.abs(ours.q - plain.q).max() < 5e-5
    assert max(ours.max_path_error, plain.max_path_error) < 1e-14
    assert np.all(ours.in_range) and np.allclose(ours.speed_ratio, plain.speed_ratio, atol=1e-5)


def test_follow_stands_still_in_a_dwell(cell, q0):
    tau = np.r_[np.arange(11) * 0.01, np.full(5, 0.1)]
    res = follow(cell, helix_targets(HELIX, tau), q0, dt=0.01)
    assert res.failure is None
    assert np.all(res.iterations[11:] == 0)
    assert np.all(res.q[11:] == res.q[10])
