"""Weaving (planning/weave.py, [weave] in the two-robot cell): the pattern's properties, and
amplitude, wavelength and dwells measured from the planned torch tip in the seam frame."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from dualweld_sim import robots, scene as scene_mod
from dualweld_sim.cells.zhang2012.planner import plan_pass
from dualweld_sim.cells.zhang2012.planner.context import pass_context, seam_model
from dualweld_sim.errors import InputError
from dualweld_sim.planning.downhand import TorchAngles
from dualweld_sim.planning.weave import Weave, WeaveSpec, lateral_in_seam_frame
from dualweld_sim.seams.base import resample_arclength

SCENES = Path(__file__).resolve().parents[1] / "scenes"


@settings(max_examples=60, deadline=None)
@given(shape=st.sampled_from(["zigzag", "sine"]), A=st.floats(1e-4, 0.02),
       L=st.floats(5e-4, 0.2), fl=st.floats(0, 0.3), fc=st.floats(0, 0.2), fr=st.floats(0, 0.3))
def test_weave_offset_stays_within_its_amplitude_and_period(shape, A, L, fl, fc, fr):
    w = Weave(shape, A, L, fl * L, fc * L, fr * L)
    s = np.linspace(0.0, 3 * L, 3001)
    y = w.offset(s)
    assert np.all(np.abs(y) <= A * (1 + 1e-12))
    assert w.offset(np.array([0.0]))[0] == 0.0                 # starts on the centre line
    assert np.allclose(w.offset(s + L), y, atol=1e-12 * A + 1e-15)   # periodic
    # the dwells: at the edges exactly +-A over their lengths, at the centre exactly 0
    a = w.sweep
    for lo, length, val in ((a, w.right, -A), (2 * a + w.right + w.centre + a, w.left, A),
                            (2 * a + w.right, w.centre, 0.0)):
        if length > 1e-9:
            mid = lo + length * np.linspace(0.01, 0.99, 7)
            assert np.allclose(w.offset(mid), val, atol=1e-12)
    # the edges are reached: right at s = a, left at s = 3a + dR + dC
    edges = w.offset(np.array([a, 3 * a + w.right + w.centre]))
    assert np.allclose(edges, [-A, A], rtol=1e-12, atol=0)


@settings(max_examples=40, deadline=None)
@given(work=st.floats(-0.7, 0.7), travel=st.floats(-0.7, 0.7), roll=st.floats(-3.1, 3.1))
def test_weave_direction_is_across_the_seam_and_the_torch(work, travel, roll):
    T = TorchAngles(travel=travel, work=work, roll=roll).T_S_T1()
    lat = lateral_in_seam_frame(T)
    assert abs(np.linalg.norm(lat) - 1) < 1e-12
    assert abs(lat[0]) < 1e-12 and abs(lat @ T[:3, 2]) < 1e-12   # not along travel nor torch
    assert lat[1] > 0


def _woven_scene(tmp_path, text):
    p = tmp_path / "woven.toml"
    p.write_text((SCENES / "zhang2012_seam2.toml").read_text() + text)
    return scene_mod.load(p)


WEAVE = """
[weave]
shape = "zigzag"
amplitude_mm = 2.0
wavelength_mm = 10.0
dwell_left_s = 0.1
dwell_right_s = 0.1
dwell_centre_s = 0.05
"""


@pytest.fixture(scope="module")
def woven(tmp_path_factory):
    sc = _woven_scene(tmp_path_factory.mktemp("weave"), WEAVE)
    arm = robots.get(sc.robot_model)
    return sc, arm, plan_pass(sc, arm)


def test_planned_tip_weaves_across_the_seam_at_the_scene_amplitude_and_wavelength(woven):
    sc, arm, plan = woven
    assert plan.failure is None
    ctx = pass_context(sc, arm)
    seam = seam_model(sc)
    w = plan.weld_index >= 0
    q1, q2, idx = plan.q[w, :6], plan.q[w, 6:], plan.weld_index[w]
    # the planned tip in work_frame (through r2's pose), against the seam (unwoven) frames
    T_tip = arm.fk(q1) @ sc.T_E1_T1
    T_u = sc.T_R1_R2 @ arm.fk(q2) @ sc.T_E2_T2 @ sc.T_T2_u
    tip_u = np.einsum("nji,nj->ni", T_u[:, :3, :3], T_tip[:, :3, 3] - T_u[:, :3, 3])
    offs = np.cumsum([0] + [len(a.frames.s) for a in ctx.arcs])
    for j, arc in enumerate(ctx.arcs):
        m = (idx >= offs[j]) & (idx < offs[j + 1])
        ii = idx[m] - offs[j]
        fr = resample_arclength(seam.arc(arc.k), s_query=arc.frames.s)
        R = fr.rotations()[ii]
        d = np.einsum("nji,nj->ni", R, tip_u[m] - fr.p[ii])       # tip - seam, seam frame
        # along the seam and along the normal: nothing (the centre line is the seam)
        assert np.abs(d[:, 0]).max() < 1e-7 and np.abs(d[:, 2]).max() < 1e-7
        y, s = d[:, 1], fr.s[ii] - fr.s[0]
        assert np.abs(y).max() == pytest.approx(2e-3, rel=0.02)
        # wavelength: the left edges' starts (y reaching +A from below), mean spacing
        at_left = y > 2e-3 * (1 - 1e-6)
        starts = s[1:][at_left[1:] & ~at_left[:-1]]
        assert np.diff(starts).mean() == pytest.approx(0.010, rel=0.02)
        # left dwell: 0.1 s at 16 mm/s = 1.6 mm, within one sample (0.16 mm at 16 mm/s; the
        # 1 s speed ramps, 8 mm at each end, are left out: the dwell is a length there)
        ends = s[:-1][at_left[:-1] & ~at_left[1:]]
        n = min(len(starts), len(ends))
        keep = (ends[:n] > starts[:n]) & (starts[:n] > 0.01) & (ends[:n] < s[-1] - 0.01)
        dwell = (ends[:n] - starts[:n])[keep]
        assert len(dwell) > 20
        assert np.abs(dwell - 1.6e-3).max() <= 0.016 * 0.01 * (1 + 1e-6)
        assert np.abs(np.diff(starts[:n][keep]) - 0.010).max() <= 0.016 * 0.01 * (1 + 1e-6)
    # downhand holds for the seam, not the weave: the part's seam normal points up at the spot
    n_R1 = np.einsum("nij,nj->ni", T_u[:, :3, :3], plan.seam_n[idx])
    tilt = np.arctan2(np.linalg.norm(n_R1[:, :2], axis=1), n_R1[:, 2])
    assert np.degrees(tilt).max() < 1e-6


def test_dwells_filling_the_wavelength_are_refused(tmp_path):
    sc = _woven_scene(tmp_path, WEAVE.replace("dwell_left_s = 0.1", "dwell_left_s = 0.6"))
    with pytest.raises(InputError, match="no time is left to sweep"):
        plan_pass(sc, robots.get(sc.robot_model))


def test_weave_needs_one_of_wavelength_and_frequency(tmp_path):
    with pytest.raises(InputError, match="exactly one of wavelength_mm and frequency_hz"):
        _woven_scene(tmp_path, WEAVE + "frequency_hz = 1.0\n")
    sc = _woven_scene(tmp_path, WEAVE.replace("wavelength_mm = 10.0", "frequency_hz = 1.6"))
    assert sc.weld.weave.frequency == 1.6
    assert sc.weld.weave.at_speed(0.016).wavelength == pytest.approx(0.010)
    assert isinstance(sc.weld.weave, WeaveSpec)
