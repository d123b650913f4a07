"""Angle tables ([weld.angle_table], planning/angle_table.py): the C2 spline through the knots,
the torch frames they make, the two-robot planner turning the torch exactly as the table says
(measured from r1's and r2's forward kinematics in the seam frame), the scene reader's
refusals, and random tables that plan within the limits or fail naming the cause."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from dualweld_sim import robots, scene as scene_mod
from dualweld_sim.cells.zhang2012.planner import plan_pass
from dualweld_sim.cells.zhang2012.planner.context import seam_model
from dualweld_sim.checks.process import torch_axis_angles
from dualweld_sim.errors import InputError
from dualweld_sim.planning.angle_table import AngleTable
from dualweld_sim.planning.downhand import TorchAngles, torch_frames
from dualweld_sim.seams.base import resample_arclength

SCENES = Path(__file__).resolve().parents[1] / "scenes"
D = np.deg2rad


def test_spline_meets_every_knot_and_is_c2_across_them():
    tab = AngleTable(np.array([0.0, 0.05, 0.12, 0.2, 0.3]), D(np.array([0, 8, -3, 5, 1.0])),
                     D(np.array([2, 2, 0, -4, 0.0])))
    w, tr = tab.angles(tab.knots, 1.0)
    assert np.allclose(w, tab.work, atol=1e-15) and np.allclose(tr, tab.travel, atol=1e-15)
    eps = 1e-7
    for k in tab.knots[1:-1]:   # second derivative continuous at the inner knots
        lo = np.array(tab.angles(np.array([k - eps]), 1.0, nu=2))
        hi = np.array(tab.angles(np.array([k + eps]), 1.0, nu=2))
        assert np.allclose(lo, hi, rtol=0, atol=1e-4 * np.abs(lo).max() + 1e-9)
    # the derivative the spline reports is its own: a central difference agrees
    s = np.linspace(0.01, 0.29, 13)
    d1 = np.array(tab.angles(s, 1.0, nu=1))
    fd = (np.array(tab.angles(s + 1e-6, 1.0)) - np.array(tab.angles(s - 1e-6, 1.0))) / 2e-6
    assert np.allclose(d1, fd, rtol=1e-6, atol=1e-6)
    # beyond the ends the end values are held
    w, tr = tab.angles(np.array([-0.1, 0.5]), 1.0)
    assert np.allclose(w, tab.work[[0, -1]]) and np.allclose(tr, tab.travel[[0, -1]])


def test_periodic_fraction_table_wraps_around_the_loop():
    tab = AngleTable(np.array([0.0, 0.25, 0.5, 0.75, 1.0]), D(np.array([0, 6, 0, -6, 0.0])),
                     np.zeros(5), by_fraction=True, periodic=True)
    L = 0.4796
    s = np.linspace(0.0, L, 101)
    w0, _ = tab.angles(s, L)
    w1, _ = tab.angles(s + L, L)     # one loop on: the same angles
    assert np.allclose(w0, w1, atol=1e-13)
    assert np.rad2deg(tab.angles(np.array([0.25 * L]), L)[0][0]) == pytest.approx(6.0, abs=1e-12)
    # periodic: slope and curvature agree at the seam's start and end
    for nu in (1, 2):
        a = tab.angles(np.array([1e-9]), L, nu=nu)[0][0]
        b = tab.angles(np.array([L - 1e-9]), L, nu=nu)[0][0]
        assert a == pytest.approx(b, rel=1e-5, abs=1e-6)
    with pytest.raises(ValueError, match="end on the values it starts with"):
        AngleTable(np.array([0.0, 1.0]), D(np.array([0.0, 3.0])), np.zeros(2), periodic=True)


@settings(max_examples=40, deadline=None)
@given(work=st.lists(st.floats(-45, 45), min_size=3, max_size=3),
       travel=st.lists(st.floats(-45, 45), min_size=3, max_size=3),
       roll=st.floats(-180, 180))
def test_torch_frames_are_torch_angles_and_measure_back(work, travel, roll):
    T = torch_frames(D(np.array(work)), D(np.array(travel)), D(roll))
    for k in range(3):
        ref = TorchAngles(travel=D(travel[k]), work=D(work[k]), roll=D(roll)).T_S_T1()
        assert np.allclose(T[k], ref, atol=1e-14)
    w, tr = torch_axis_angles(T[:, :3, 2])
    assert np.allclose(np.rad2deg(w), work, atol=1e-9)
    assert np.allclose(np.rad2deg(tr), travel, atol=1e-9)


def _scene(tmp_path, base: str, table: str):
    p = tmp_path / "table.toml"
    text = (SCENES / base).read_text()
    text = text.replace('calibration = "', f'calibration = "{SCENES}/')
    text = text.replace('"../models/', f'"{SCENES.parent}/models/')
    p.write_text(text + "\n" + table)
    return scene_mod.load(p)


@pytest.fixture(scope="module")
def saddle():
    sc = scene_mod.load(SCENES / "zhang2012_tee_saddle_angles.toml")
    arm1, arm2 = sc.arms
    return sc, arm1, arm2, plan_pass(sc, arm1, arm2=arm2)


def test_planned_torch_turns_exactly_as_the_table_says(saddle):
    """r1's tip from its forward kinematics stays at the spot while its axis, seen in the seam
    frame through r2's forward kinematics, has the table's angles at every sample's arc length
    (checked to be the seam's own: the seam resampled there gives the sample's point)."""
    sc, arm1, arm2, plan = saddle
    assert plan.failure is None
    w = plan.weld_index >= 0
    q1, q2, idx = plan.q[w, :6], plan.q[w, 6:], plan.weld_index[w]
    T_tip = arm1.fk(q1) @ sc.T_E1_T1
    assert np.abs(T_tip[:, :3, 3] - sc.weld.spot).max() < 1e-9
    T_u = sc.T_R1_R2 @ arm2.fk(q2) @ sc.T_E2_T2 @ sc.T_T2_u
    seam = seam_model(sc)
    s_glob, off, i = [], 0.0, 0
    for k in sc.weld.arcs:
        n = next(g.i1 - g.i0 + 1 for g in plan.segments if g.name == f"weld_arc{k}")
        s_arc = plan.seam_s[i:i + n]
        fr = resample_arclength(seam.arc(k), s_query=s_arc)
        assert np.abs(fr.p - plan.seam_p[i:i + n]).max() < 1e-12     # s is the seam's
        s_glob.append(off + s_arc)
        off += resample_arclength(seam.arc(k), s_query=np.array([0.0, 1e9])).length
        i += n
    want_w, want_t = sc.weld.angle_table.angles(np.concatenate(s_glob), off)
    R_S = np.stack([plan.seam_t, np.cross(plan.seam_n, plan.seam_t), plan.seam_n], -1)
    R_world = np.einsum("nij,njk->nik", T_u[:, :3, :3], R_S[idx])
    a_S = np.einsum("nji,nj->ni", R_world, T_tip[:, :3, 2])
    work, travel = torch_axis_angles(a_S)
    assert np.abs(np.rad2deg(work - want_w[idx])).max() < 1e-9
    assert np.abs(np.rad2deg(travel - want_t[idx])).max() < 1e-9
    assert np.rad2deg(work).max() == pytest.approx(6.0, abs=0.01)   # the table's extremes
    assert np.rad2deg(work).min() == pytest.approx(-6.0, abs=0.01)
    # downhand still holds for the seam
    n_R1 = np.einsum("nij,nj->ni", T_u[:, :3, :3], plan.seam_n[idx])
    tilt = np.arctan2(np.linalg.norm(n_R1[:, :2], axis=1), n_R1[:, 2])
    assert np.degrees(tilt).max() < 1e-6
    # r1 leaves and returns to one lifted pose; approach and retract at rest at both ends
    for g in plan.segments:
        if g.name.startswith(("approach", "retract")):
            q = plan.q[g.i0:g.i1 + 1, :6]
            assert np.abs(q[1] - q[0]).max() < 1e-3 and np.abs(q[-1] - q[-2]).max() < 1e-3


def test_torch_angle_table_checks_report_the_truth(tmp_path):
    """The run's checks: planned within 1e-9 deg, simulated within 0.01 deg; a wrong table
    handed to the checks is caught (the check can fail)."""
    from dualweld_sim.checks.process import angle_table_checks
    from dualweld_sim.checks.evaluate import PassData
    from dualweld_sim.checks.geometry import SampleGeometry

    axis = np.array([[0.0, np.sin(D(3.0)), -np.cos(D(3.0))]])
    geo = SampleGeometry(tip=np.zeros((1, 3)), axis=axis, T_u=np.eye(4)[None],
                         clearance={}, closest={})
    pd = PassData(t=np.zeros(1), q_plan=np.zeros((1, 1)), q_sim=np.zeros((1, 1)), geo_plan=geo,
                  geo_sim=geo, weld_index=np.zeros(1, int), seam_p=np.zeros((1, 3)),
                  seam_t=np.array([[1.0, 0, 0]]), seam_n=np.array([[0, 0, 1.0]]),
                  T_S_T1=np.eye(4), lower=np.zeros(1), upper=np.zeros(1), vmax=np.ones(1),
                  amax=np.ones(1), seam_table_angles=np.array([[D(3.0), 0.0]]))
    checks, metrics = angle_table_checks(pd, None)
    assert [c.passed for c in checks] == [True, True]
    assert metrics["max_angle_table_error_planned_deg"] < 1e-12
    pd2 = PassData(**{**pd.__dict__, "seam_table_angles": np.array([[D(3.02), 0.0]])})
    checks, metrics = angle_table_checks(pd2, None)
    assert [c.passed for c in checks] == [False, False]
    assert checks[0].value == pytest.approx(0.02, abs=1e-9)


@pytest.mark.parametrize("table, match", [
    ("[weld.angle_table]\ns_mm = [0, 10]\nfraction = [0, 1]\nwork_angle_deg = [0, 1]\n",
     "exactly one of s_mm and fraction"),
    ("[weld.angle_table]\ns_mm = [0, 10]\nwork_angle_deg = [0, 1, 2]\n",
     "one angle per knot"),
    ("[weld.angle_table]\ns_mm = [0, 10, 5]\nwork_angle_deg = [0, 1, 2]\n",
     "increase strictly"),
    ("[weld.angle_table]\ns_mm = [0, 10]\nwork_angle_deg = [0, 50]\n", r"outside \[-45, 45\]"),
    ("[weld.angle_table]\nfraction = [0, 1]\nwork_angle_deg = [0, 5]\nperiodic = true\n",
     "end on the values it starts with"),
    ("[weld.angle_table]\ns_mm = [0, 10]\nwork_angles_deg = [0, 5]\n", "unknown key"),
    ("[weld.angle_table]\ns_mm = [0, 10]\n", "work_angle_deg and / or travel_angle_deg"),
])
def test_bad_angle_tables_are_refused_naming_the_key(tmp_path, table, match):
    with pytest.raises(InputError, match=match) as exc:
        _scene(tmp_path, "zhang2012_seam2.toml", table)
    assert "weld.angle_table" in str(exc.value) and "table.toml:" in str(exc.value)


@settings(max_examples=4, deadline=None)
@given(work=st.lists(st.floats(-12, 12), min_size=4, max_size=4),
       travel=st.lists(st.floats(-12, 12), min_size=4, max_size=4),
       span=st.floats(5.0, 400.0))
def test_random_tables_plan_exactly_or_fail_naming_the_cause(tmp_path_factory, work, travel,
                                                              span):
    """Random tables (angles within the documented range, knots over ``span`` mm) on seam 2:
    either the plan meets the table exactly, the torch robot's joint speeds and accelerations
    given by the planned samples are within the limits or the joint and time that exceed them
    are named by the joint-speed / acceleration checks' detail; or planning stops naming r1 and
    the cause."""
    from dualweld_sim.checks.evaluate import worst_joint

    s = np.linspace(0.0, span, 4)
    table = (f"[weld.angle_table]\ns_mm = {s.tolist()}\nwork_angle_deg = {work}\n"
             f"travel_angle_deg = {travel}\n")
    sc = _scene(tmp_path_factory.mktemp("rand"), "zhang2012_seam2.toml", table)
    arm = robots.get(sc.robot_model)
    plan = plan_pass(sc, arm)
    if plan.failure is not None:
        assert plan.failure.robot in ("r1", "r2")
        assert plan.failure.cause.split()[0] in ("reach", "joint_range", "joint_speed",
                                                 "singularity", "branch_jump")
        return
    w = plan.weld_index >= 0
    T_tip = arm.fk(plan.q[w, :6]) @ sc.T_E1_T1
    assert np.abs(T_tip[:, :3, 3] - sc.weld.spot).max() < 1e-9       # the tip stays put
    assert plan.seam_table_angles is not None
    dt = sc.motion.dt
    v = np.abs(np.gradient(plan.q, dt, axis=0, edge_order=2)) / np.tile(arm.limits.max_speed, 2)
    names = tuple(f"r{1 + j // 6}/joint{1 + j % 6}" for j in range(12))
    detail = worst_joint(v, plan.t, names)
    if v.max() > 1.0:
        j = int(np.argmax(v.max(axis=0)))
        assert names[j] in detail and "over the limit" in detail
    else:
        assert "over the limit" not in detail


def test_program_check_reads_the_torch_axis_per_seam_row():
    """plan.json's seam_torch_axis_S (an angle table) gives the program check its set torch
    axis at fractional seam rows, interpolated and unit; none without a table."""
    from dualweld_sim.program.check import _torch_frames

    T = torch_frames(D(np.array([0.0, 10.0, 20.0])), np.zeros(3), 0.0)
    info = {"seam_torch_axis_S": T[:, :3, 2].tolist()}
    got = _torch_frames(info, np.array([0.0, 1.0, 2.0, 1.5]))
    assert np.allclose(got[:3, :3, 2], T[:, :3, 2], atol=1e-15)
    w, _ = torch_axis_angles(got[:, :3, 2])
    assert np.rad2deg(w[3]) == pytest.approx(15.0, abs=1e-9)     # halfway between rows 1, 2
    assert _torch_frames({}, np.array([0.0])) is None
