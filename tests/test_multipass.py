"""Multi-pass welding ([[passes]], two-robot cell): each pass's offset and torch angles measured
from the planned torch tip (the arms' own FK) in the seam frame, the passes joined into one
trajectory, per-pass cycle times, a scene without [[passes]] unchanged, bad input refused.

Kept fast: seam 2's arc 1 only, at 40 mm/s (planning only, no simulation)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from dualweld_sim import cells, robots, scene as scene_mod
from dualweld_sim.cells.zhang2012.planner import plan_pass
from dualweld_sim.cells.zhang2012.planner.context import seam_model
from dualweld_sim.cells.zhang2012.planner.passes import plan_passes
from dualweld_sim.checks.evaluate import PassData
from dualweld_sim.checks.geometry import SampleGeometry
from dualweld_sim.checks.passes import measured_offsets, pass_offset_check
from dualweld_sim.errors import InputError
from dualweld_sim.planning.cycle import cycle_time
from dualweld_sim.planning.downhand import TorchAngles
from dualweld_sim.planning.weave import WeaveSpec, lateral_in_seam_frame
from dualweld_sim.seams.base import resample_arclength

SCENES = Path(__file__).resolve().parents[1] / "scenes"

PASSES = """
[[passes]]
name = "root"

[[passes]]
name = "fill"
lateral_mm = 1.5
vertical_mm = 2.5
work_angle_shift_deg = 3.0
travel_angle_shift_deg = -2.0

[passes.weave]
shape = "sine"
amplitude_mm = 1.0
wavelength_mm = 10.0

[passes.schedule]
speed_mm_s = 30.0
current_a = 170.0
"""


def _text(extra: str = "") -> str:
    """Seam 2's scene, arc 1 at 40 mm/s, with ``extra`` appended (at the top: "TOP:...")."""
    text = (SCENES / "zhang2012_seam2.toml").read_text()
    text = text.replace("arcs = [1, 2]", "arcs = [1]").replace("speed_mm_s = 16.0",
                                                               "speed_mm_s = 40.0")
    if extra.startswith("TOP:"):
        return extra[4:] + text
    return text + extra


def _load(tmp_path: Path, extra: str, name: str = "mp.toml"):
    p = tmp_path / name
    p.write_text(_text(extra))
    return scene_mod.load(p)


def _plan(sc):
    arm1, arm2 = sc.arms
    if not sc.passes:
        return plan_pass(sc, arm1, arm2=arm2)
    return plan_passes(sc, arm1, None, arm2,
                       lambda s, ref: plan_pass(s, arm1, arm2=arm2, r1_ref=ref))


@pytest.fixture(scope="module")
def multi(tmp_path_factory):
    sc = _load(tmp_path_factory.mktemp("mp"), PASSES)
    return sc, _plan(sc)


def _fk_geometry(sc, q: np.ndarray) -> SampleGeometry:
    """Torch tip, axis and work frame in R1 from the arms' own FK (not MuJoCo's)."""
    arm1, arm2 = sc.arms
    T_tip = arm1.fk(q[:, :6]) @ sc.T_E1_T1
    T_u = sc.T_R1_R2 @ arm2.fk(q[:, 6:]) @ sc.T_E2_T2 @ sc.T_T2_u
    return SampleGeometry(tip=T_tip[:, :3, 3], axis=T_tip[:, :3, 2], T_u=T_u, clearance={},
                          closest={})


def _pass_data(sc, plan) -> PassData:
    geo = _fk_geometry(sc, plan.q)
    z = np.zeros(12)
    return PassData(t=plan.t, q_plan=plan.q, q_sim=plan.q, geo_plan=geo, geo_sim=geo,
                    weld_index=plan.weld_index, seam_p=plan.seam_p, seam_t=plan.seam_t,
                    seam_n=plan.seam_n, T_S_T1=plan.T_S_T1, lower=z, upper=z, vmax=z + 1,
                    amax=z + 1, passes=plan.passes)


def test_pass_offsets_measured_from_the_planned_tip_within_0_01_mm(multi):
    sc, plan = multi
    assert plan.failure is None
    lay = plan.passes
    assert lay.names == ("root", "fill")
    geo = _fk_geometry(sc, plan.q)
    w = plan.weld_index >= 0
    k = lay.pass_of[plan.weld_index[w]]
    R_u, o_u = geo.T_u[w, :3, :3], geo.T_u[w, :3, 3]
    tip_u = np.einsum("nji,nj->ni", R_u, geo.tip[w] - o_u)
    # the seam point under each tip, found on the seam model itself: the nearest of a dense
    # sampling, then one step along the tangent (the offset is normal to the seam)
    arc = seam_model(sc).arc(1)
    L = resample_arclength(arc, s_query=np.array([0.0, 1e9])).length
    dense = resample_arclength(arc, s_query=np.linspace(0.0, L, 40001))
    j = cKDTree(dense.p).query(tip_u)[1]
    s1 = dense.s[j] + np.einsum("ni,ni->n", tip_u - dense.p[j], dense.t[j])
    fr = resample_arclength(arc, s_query=np.clip(s1, 0.0, L))
    d = np.einsum("nji,nj->ni", fr.rotations(), tip_u - fr.p)      # tip - seam, seam frame
    # the root: on the seam; the fill: its offsets plus its sine weave (at 30 mm/s), across
    # the groove as the fill's torch angles leave it free
    assert np.abs(d[k == 0]).max() < 1e-8
    f = k == 1
    ang = TorchAngles(travel=sc.weld.travel_angle + np.deg2rad(-2.0),
                      work=sc.weld.work_angle + np.deg2rad(3.0), roll=sc.weld.torch_roll)
    lat = lateral_in_seam_frame(ang.T_S_T1())
    y = WeaveSpec("sine", 1e-3, 10e-3, None).at_speed(0.030).offset(fr.s[f])
    want = (1.5e-3 + y)[:, None] * lat + 2.5e-3 * np.array([0.0, 0.0, 1.0])
    assert np.abs(d[f] - want).max() < 1e-5                        # 0.01 mm
    assert np.abs(d[f] - want).max() < 1e-6                        # in fact, to 1 um
    assert np.ptp(d[f] @ lat) == pytest.approx(2e-3, rel=0.02)     # the weave is there
    # the check agrees, and fails when the scene's offset is 0.02 mm away from the plan's
    pd = _pass_data(sc, plan)
    chk, met = pass_offset_check(pd)
    assert chk.passed and chk.value < 1e-5 and met["max_pass_offset_error_mm"] == chk.value
    meas = measured_offsets(pd)
    fill = meas["pass"] == 1
    assert np.abs(meas["lateral"][fill] - 1.5e-3).max() < 1e-8
    assert np.abs(meas["vertical"][fill] - 2.5e-3).max() < 1e-8
    moved = replace(lay, offsets=lay.offsets + np.array([[0.0, 0.0], [2e-5, 0.0]]))
    bad, _ = pass_offset_check(replace(pd, passes=moved))
    assert not bad.passed and bad.value == pytest.approx(0.02, rel=1e-3)


def test_angle_shifts_measured_from_the_planned_torch(multi):
    sc, plan = multi
    pd = _pass_data(sc, plan)
    m = measured_offsets(pd)
    base_w, base_t = sc.weld.work_angle, sc.weld.travel_angle
    for p, (dw, dt) in enumerate([(0.0, 0.0), (3.0, -2.0)]):
        sel = m["pass"] == p
        assert sel.sum() > 100
        assert np.abs(np.rad2deg(m["work"][sel] - base_w) - dw).max() < 1e-6
        assert np.abs(np.rad2deg(m["travel"][sel] - base_t) - dt).max() < 1e-6
    # and the torch axis is each pass's, measured independently of the check: the angle
    # between the planned axis and the pass's set axis, in the seam frame
    geo = pd.geo_plan
    w = plan.weld_index >= 0
    idx = plan.weld_index[w]
    lay = plan.passes
    R_u = geo.T_u[w, :3, :3]
    R_S = np.stack([lay.seam_t[idx], np.cross(lay.seam_n[idx], lay.seam_t[idx]),
                    lay.seam_n[idx]], axis=-1)
    a = np.einsum("nji,nj->ni", R_S, np.einsum("nji,nj->ni", R_u, geo.axis[w]))
    want = lay.axis_S[lay.pass_of[idx]]
    assert np.degrees(np.arccos(np.clip(np.sum(a * want, axis=1), -1, 1))).max() < 1e-5
    # the fill's axis differs from the root's by the shifts (not the root's angles echoed)
    assert np.degrees(np.arccos(lay.axis_S[0] @ lay.axis_S[1])) > 3.0


def test_passes_join_into_one_trajectory_and_cycle_times_sum(multi):
    sc, plan = multi
    names = [s.name for s in plan.segments]
    assert names[0].startswith("root_") and "fill_weld_arc1" in names
    assert "fill_move_to_start" in names and "root_return_home" not in names
    assert all(s.pass_name == s.name.split("_")[0] for s in plan.segments)
    # contiguous segments sharing boundary samples, the whole at rest at the pass boundary
    for a, b in zip(plan.segments, plan.segments[1:]):
        assert a.i1 == b.i0
    link = plan.segments[names.index("fill_move_to_start")]
    qd = np.diff(plan.q[link.i0:link.i1 + 1], axis=0) / (plan.t[1] - plan.t[0])
    assert np.abs(qd[[0, -1]]).max() < 0.01 * np.abs(qd).max()     # from rest to rest
    c = cycle_time(plan)
    assert [p["name"] for p in c["passes"]] == ["root", "fill"]
    assert sum(p["total_s"] for p in c["passes"]) == pytest.approx(c["total_s"], abs=1e-9)
    assert c["total_s"] == pytest.approx(plan.t[-1], abs=1e-9)
    # the fill travels at its own schedule's 30 mm/s, the root at [weld]'s 40: the fill's
    # arc-on time is the longer by the ratio (less the equal ramp share)
    on = {p["name"]: p["arc_on_s"] for p in c["passes"]}
    assert on["fill"] > on["root"] * 1.2
    assert sc.schedule.for_segment("fill_weld_arc1").current == 170.0
    # seam samples: the passes' in order, their times increasing
    assert np.all(np.diff(plan.seam_time) > 0)


def test_scene_without_passes_is_one_pass_as_before(tmp_path):
    plain = _load(tmp_path, "", "plain.toml")
    assert plain.passes == () and plain.weld.offset == (0.0, 0.0)
    p0 = _plan(plain)
    assert p0.passes is None and all(s.pass_name == "" for s in p0.segments)
    assert [s.name for s in p0.segments][:2] == ["approach_arc1", "weld_arc1"]
    # one [[passes]] entry at zero offsets and shifts plans the very same joints
    one = _load(tmp_path, '\n[[passes]]\nname = "only"\n', "one.toml")
    p1 = _plan(one)
    assert np.array_equal(p1.q, p0.q) and np.array_equal(p1.weld_index, p0.weld_index)
    assert [s.name for s in p1.segments] == [f"only_{s.name}" for s in p0.segments]


@pytest.mark.parametrize("extra, match", [
    ('\n[[passes]]\nname = "a"\nlateral = 1.0\n', r'\[passes\] unknown key "lateral".*lateral_mm'),
    ('\n[[passes]]\nname = "a"\nlateral_mm = 80.0\n', r"\[passes\] pass a: lateral_mm = 80"),
    ('\n[[passes]]\nname = "a"\nwork_angle_shift_deg = "x"\n',
     r"work_angle_shift_deg must be a finite number"),
    ('\n[[passes]]\nname = "a"\n[[passes]]\nname = "a"\n', r'name "a" is given twice'),
    ('\n[[passes]]\nname = "2nd"\n', r"name must start with a letter"),
    ('TOP:passes = 3\n', r"\[passes\] passes must be a non-empty array"),
    ('\n[[passes]]\nname = "a"\n[passes.weave]\nshape = "sine"\namplitude_mm = 1.0\n',
     r"\[passes.weave\] give exactly one of wavelength_mm"),
    ('\n[[passes]]\nname = "a"\n[passes.weave]\nshape = "sine"\namp = 1.0\n',
     r'\[passes.weave\] unknown key "amp"'),
    ('\n[[passes]]\nname = "a"\n[passes.schedule]\ncurrent = 1.0\n',
     r'\[passes.schedule\] unknown key "current"'),
    ('\n[[passes]]\nname = "a"\n[passes.schedule]\nspeed_mm_s = 0.0\n',
     r"\[passes.schedule\] speed_mm_s = 0"),
    ('\n[[schedule.segments]]\nsegment = "weld_arc1"\ncurrent_a = 1.0\n'
     '\n[[passes]]\nname = "a"\n', r'segment "weld_arc1" is not a weld segment of the passes'),
])
def test_bad_passes_are_refused_naming_the_key(tmp_path, extra, match):
    with pytest.raises(InputError, match=match):
        _load(tmp_path, extra)


def test_a_shift_beyond_the_weld_angle_range_is_refused(tmp_path):
    p = tmp_path / "shift.toml"
    p.write_text(_text('\n[[passes]]\nname = "a"\n[[passes]]\ntravel_angle_shift_deg = 30.0\n')
                 .replace("travel_angle_deg = 0.0", "travel_angle_deg = 20.0"))
    with pytest.raises(InputError, match=r"\[passes\] pass p2: travel_angle_shift_deg takes "
                       r"the angle to 50 deg"):
        scene_mod.load(p)


def test_a_pass_segment_entry_overrides_its_pass_schedule(tmp_path):
    sc = _load(tmp_path, PASSES + '\n[[schedule.segments]]\nsegment = "fill_weld_arc1"\n'
               'voltage_v = 24.0\n')
    s = sc.schedule.for_segment("fill_weld_arc1")
    assert (s.current, s.voltage, s.speed) == (170.0, 24.0, pytest.approx(0.030))
    assert sc.schedule.for_segment("root_weld_arc1").current is None
    assert cells.get(sc.cell).name == "zhang2012"


def test_each_pass_is_drawn_as_its_own_bead_and_named_in_the_overlay(multi):
    from dualweld_sim.planning.passes import pass_rgba
    from dualweld_sim.render.pass_video import pass_label_at, plan_beads
    from dualweld_sim.view.page import _passes

    _, plan = multi
    w = plan.weld_index
    laid = np.maximum.accumulate(np.where(w >= 0, w + 1, 0)).astype(float)
    beads = plan_beads(plan, laid)
    assert len(beads) == 2 and beads[0].rgba == pass_rgba(0) != beads[1].rgba == pass_rgba(1)
    n0 = int(np.sum(plan.passes.pass_of == 0))
    assert len(beads[0].points) == n0 and len(beads[1].points) == len(plan.seam_p) - n0
    # laid per pass: the root's bead is complete before the fill's starts, and the two add up
    assert np.array_equal(beads[0].count + beads[1].count, laid)
    i_fill = plan.segments[[s.name for s in plan.segments].index("fill_weld_arc1")].i0
    assert beads[0].count[i_fill] == n0 and beads[1].count[i_fill] <= 1
    labels = pass_label_at(plan)
    assert labels[0] == "   pass root (1/2)" and labels[i_fill + 1] == "   pass fill (2/2)"
    arrays: dict = {}
    assert [p["name"] for p in _passes(plan, arrays)] == ["root", "fill"]
    assert np.array_equal(arrays["seam_pass"], plan.passes.pass_of)
    # one pass: one bead in the settings' colour, no labels, nothing added to the page
    single = replace(plan, passes=None)
    assert plan_beads(single, laid).rgba is None and set(pass_label_at(single)) == {""}
    assert _passes(single, {}) == []


def test_the_budget_counts_every_pass_at_its_speed(multi, tmp_path):
    from dualweld_sim import budget

    sc, _ = multi
    plain = _load(tmp_path, "", "plain.toml")
    d1 = budget.weld_duration(plain)[0]            # arc 1 at 40 mm/s
    d2 = budget.weld_duration(sc)[0]               # the root at 40, the fill at 30 mm/s
    ramps = 2 * sc.weld.ramp + 10.0
    assert d2 == pytest.approx(d1 + (d1 - ramps) * 40.0 / 30.0 + ramps, rel=1e-12)


def test_program_check_of_a_multipass_run_uses_each_pass_torch_angles(tmp_path):
    """The RAPID program of a root + fill run, read back and re-simulated: the torch angle is
    checked against each pass's own (shifted) angles (plan.json's per-row axis), so the fill's
    3 deg work and -2 deg travel shift is no deviation; seam and downhand within the issue's
    0.05 mm / 0.1 deg. (The woven fill needs many targets; their count is not asserted.)"""
    from dualweld_sim import pipeline
    from dualweld_sim.program.check import check_program

    sc = _load(tmp_path, PASSES.replace('shape = "sine"', 'shape = "zigzag"'))
    res = pipeline.run(sc, tmp_path / "out", video=False, plots=False, html=False,
                       progress=False)
    assert res.report["passed"], res.report["failed_checks"]
    (r,) = check_program(tmp_path / "out" / "program")
    m = r.metrics
    assert m["max_torch_angle_deviation_deg"] <= 0.1
    assert m["max_seam_deviation_mm"] <= 0.05 and m["max_downhand_deviation_deg"] <= 0.1
    assert m["collisions"] == []
