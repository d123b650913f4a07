"""The weld schedule ([schedule], [[schedule.segments]]): read in SI, refused where wrong,
carried to report.json, its speed and start / crater dwells honoured in the timing of both
cells."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dualweld_sim import robots, scene as scene_mod
from dualweld_sim.cells.my2019_positioner.planner import plan_helix_pass
from dualweld_sim.cells.zhang2012.planner import plan_pass
from dualweld_sim.errors import InputError
from dualweld_sim.planning.cycle import cycle_time, schedule_report
from dualweld_sim.robots import fdv8

SCENES = Path(__file__).resolve().parents[1] / "scenes"
SCHEDULE = """
[schedule]
current_a = 180.0
voltage_v = 22.5
wire_feed_m_min = 7.5
start_dwell_s = 0.3
crater_dwell_s = 0.5

[[schedule.segments]]
segment = "{seg}"
current_a = 165.0
{extra}
"""


def _scene(tmp_path: Path, base: str, seg: str, extra: str = ""):
    p = tmp_path / base
    p.write_text((SCENES / base).read_text() + SCHEDULE.format(seg=seg, extra=extra))
    return scene_mod.load(p)


def test_schedule_is_read_in_si_and_merged_per_segment(tmp_path):
    sc = _scene(tmp_path, "zhang2012_seam2.toml", "weld_arc2", "speed_mm_s = 12.0")
    s, a2 = sc.schedule.seam, sc.schedule.for_segment("weld_arc2")
    assert (s.current, s.voltage, s.start_dwell, s.crater_dwell) == (180.0, 22.5, 0.3, 0.5)
    assert s.wire_feed == pytest.approx(7.5 / 60.0) and s.speed is None
    assert a2.current == 165.0 and a2.voltage == 22.5 and a2.speed == pytest.approx(0.012)
    assert sc.schedule.for_segment("weld_arc1") == s
    assert scene_mod.load().schedule.seam.current is None      # no [schedule]: nothing


@pytest.mark.parametrize("extra, match", [
    ("amps = 3.0", 'unknown key "amps"'),
    ("voltage_v = 500.0", "voltage_v"),
    ("start_dwell_s = -1.0", "start_dwell_s"),
])
def test_bad_schedule_keys_are_refused(tmp_path, extra, match):
    with pytest.raises(InputError, match=match):
        _scene(tmp_path, "zhang2012_seam2.toml", "weld_arc2", extra)


def test_a_segment_the_pass_does_not_have_is_refused(tmp_path):
    sc = _scene(tmp_path, "zhang2012_seam2.toml", "weld_arc7")
    with pytest.raises(InputError, match="weld_arc7.*weld_arc1, weld_arc2"):
        plan_pass(sc, robots.get(sc.robot_model))


@pytest.fixture(scope="module")
def zhang_pair(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sched")
    sc = _scene(tmp, "zhang2012_seam2.toml", "weld_arc2", "speed_mm_s = 12.0")
    arm = robots.get(sc.robot_model)
    return sc, plan_pass(sc, arm), plan_pass(scene_mod.load(), arm)


def test_zhang_dwells_are_arc_on_at_rest_and_the_speed_is_the_segments(zhang_pair):
    sc, plan, base = zhang_pair
    assert plan.failure is None
    seg = {s.name: s for s in plan.segments}
    names = [s.name for s in plan.segments]
    i = names.index("weld_arc1")
    assert names[i - 1:i + 2] == ["start_dwell_arc1", "weld_arc1", "crater_dwell_arc1"]
    for k in (1, 2):
        for name, T in ((f"start_dwell_arc{k}", 0.3), (f"crater_dwell_arc{k}", 0.5)):
            s = seg[name]
            assert s.welding and s.dwell and s.t1 - s.t0 == pytest.approx(T, abs=1e-9)
            q = plan.q[s.i0:s.i1 + 1]
            assert np.abs(q - q[0]).max() == 0.0              # the torch at rest on the seam
    # the dwell holds the weld's first / last configuration: on the seam start / end
    assert np.array_equal(plan.q[seg["start_dwell_arc1"].i1], plan.q[seg["weld_arc1"].i0])
    assert plan.weld_index[seg["weld_arc1"].i0] == 0
    # arc 1 as before; arc 2 at 12 mm/s instead of 16: its constant-speed part 4/3 as long
    b = {s.name: s for s in base.segments}
    d1 = seg["weld_arc1"].t1 - seg["weld_arc1"].t0
    assert d1 == pytest.approx(b["weld_arc1"].t1 - b["weld_arc1"].t0, abs=1e-9)
    L = 0.31972  # one arc (m); duration = ramp + L / speed
    assert seg["weld_arc2"].t1 - seg["weld_arc2"].t0 == pytest.approx(1.0 + L / 0.012, abs=0.02)
    c = cycle_time(plan)
    assert c["dwell_s"] == pytest.approx(2 * (0.3 + 0.5), abs=1e-9)
    assert c["total_s"] - cycle_time(base)["total_s"] == pytest.approx(
        1.6 + (seg["weld_arc2"].t1 - seg["weld_arc2"].t0) - (b["weld_arc2"].t1 - b["weld_arc2"].t0),
        abs=1e-9)
    rep = schedule_report(sc.schedule, plan)
    a1, a2 = rep["segments"]
    assert (a1["segment"], a1["current_a"], a1["voltage_v"]) == ("weld_arc1", 180.0, 22.5)
    assert a1["wire_feed_m_min"] == pytest.approx(7.5)
    assert a1["speed_mm_s"] == pytest.approx(16.0, rel=1e-6)
    assert a2["current_a"] == 165.0 and a2["speed_mm_s"] == pytest.approx(12.0, rel=1e-6)
    assert a2["start_dwell_s"] == pytest.approx(0.3) and a2["crater_dwell_s"] == pytest.approx(0.5)


def test_positioner_dwells_and_refusals(tmp_path):
    sc = _scene(tmp_path, "my2019_fdv8_helix.toml", "weld")
    cell = fdv8.make_cell(sc.torch_tilt)
    plan = plan_helix_pass(sc, cell)
    assert plan.failure is None
    seg = {s.name: s for s in plan.segments}
    names = [s.name for s in plan.segments]
    assert names == ["move_to_start", "approach", "start_dwell", "weld", "crater_dwell",
                     "retract", "return_home"]
    for name, T in (("start_dwell", 0.3), ("crater_dwell", 0.5)):
        s = seg[name]
        assert s.welding and s.dwell and s.t1 - s.t0 == pytest.approx(T, abs=1e-9)
        assert np.abs(plan.q[s.i0:s.i1 + 1] - plan.q[s.i0]).max() == 0.0
        assert np.all(plan.weld_index[s.i0 + 1:s.i1] == -1)
    w = seg["weld"]
    assert plan.weld_index[w.i0] == 0 and np.all(plan.weld_index[w.i0:w.i1 + 1] >= 0)
    assert len(plan.seam_time) == (plan.weld_index >= 0).sum()
    assert schedule_report(sc.schedule, plan)["segments"][0]["current_a"] == 165.0
    bad = _scene(tmp_path, "my2019_fdv8_helix.toml", "weld", "speed_mm_s = 5.0")
    with pytest.raises(InputError, match="speed_mm_s"):
        plan_helix_pass(bad, cell)
