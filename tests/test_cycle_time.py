"""Cycle time (planning/cycle.py): totals, per pass and per segment, from a plan's segments,
and as report.json / report.md carry it."""
from __future__ import annotations

import numpy as np
import pytest

from dualweld_sim.planning.cycle import cycle_time
from dualweld_sim.report.cycle_table import cycle_markdown
from dualweld_sim.planning.plan import Plan, Segment
from dualweld_sim.report.summary import build_report, report_markdown


def _plan(segments: list[Segment]) -> Plan:
    n = segments[-1].i1 + 1
    z = np.zeros((0, 3))
    return Plan(t=np.arange(n) * 0.01, q=np.zeros((n, 2)), segments=segments,
                weld_index=np.full(n, -1), seam_p=z, seam_t=z, seam_n=z,
                seam_time=np.zeros(0), T_S_T1=np.eye(4))


def _seg(name, i0, i1, welding=False, dwell=False, pass_name=""):
    return Segment(name, i0, i1, i0 * 0.01, i1 * 0.01, welding, dwell, pass_name)


def test_totals_add_up_by_kind():
    segs = [_seg("move_to_start", 0, 150), _seg("approach", 150, 450),
            _seg("start_dwell", 450, 500, True, True), _seg("weld", 500, 2600, True),
            _seg("crater_dwell", 2600, 2680, True, True), _seg("retract", 2680, 2980),
            _seg("return_home", 2980, 3100)]
    c = cycle_time(_plan(segs))
    assert c["total_s"] == pytest.approx(31.0)
    assert c["arc_on_s"] == pytest.approx(0.5 + 21.0 + 0.8)
    assert c["dwell_s"] == pytest.approx(1.3)
    assert c["travel_s"] == pytest.approx(21.0)
    assert c["air_s"] == pytest.approx(1.5 + 3.0 + 3.0 + 1.2)
    assert c["arc_on_s"] + c["air_s"] == pytest.approx(c["total_s"])
    assert [s["kind"] for s in c["segments"]] == ["air", "air", "dwell", "weld", "dwell", "air",
                                                  "air"]
    assert [p["name"] for p in c["passes"]] == ["pass1"]
    assert c["passes"][0]["total_s"] == pytest.approx(31.0)


def test_per_pass_groups_segments_in_order():
    segs = [_seg("approach_root", 0, 100, pass_name="root"),
            _seg("weld_root", 100, 1100, True, pass_name="root"),
            _seg("move_fill1", 1100, 1300, pass_name="fill1"),
            _seg("weld_fill1", 1300, 2800, True, pass_name="fill1")]
    c = cycle_time(_plan(segs))
    assert [p["name"] for p in c["passes"]] == ["root", "fill1"]
    assert c["passes"][0]["arc_on_s"] == pytest.approx(10.0)
    assert c["passes"][1]["air_s"] == pytest.approx(2.0)
    assert sum(p["total_s"] for p in c["passes"]) == pytest.approx(c["total_s"])


def test_report_carries_the_cycle_time_in_json_and_markdown():
    segs = [_seg("approach", 0, 300), _seg("weld", 300, 2400, True), _seg("retract", 2400, 2700)]
    rep = build_report("x", [], {}, [], {"cycle_time": cycle_time(_plan(segs))})
    assert rep["cycle_time"]["total_s"] == pytest.approx(27.0)
    md = report_markdown(rep)
    assert "## Cycle time" in md
    assert "| whole run | 27.00 | 21.00 | 21.00 | 0.00 | 6.00 |" in md
    assert "| weld | pass1 | weld | 21.00 |" in md
    assert cycle_markdown({}) == []
