"""report.md's first lines (weld speed, seam length, torch angles), the arc-welding speed
warning (report and ``scene check``) and the likely remedy of a failure."""
from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from dualweld_sim import cells
from dualweld_sim.cli import main
from dualweld_sim.planning.downhand import TorchAngles
from dualweld_sim.report.remedy import remedies
from dualweld_sim.report.summary import report_markdown
from dualweld_sim.report.weld_summary import speed_warning, torch_angles_deg, weld_summary


def _plan(speed: float, angles: TorchAngles = TorchAngles()):
    """Two straight pieces welded at ``speed`` (m/s): about 100 mm along x from t = 2 s, then,
    after a 20 s air move, about 50 mm along y; samples every 10 ms. Also returns the welded
    length (m)."""
    dt = 0.01
    n1, n2 = int(round(0.1 / speed / dt)), int(round(0.05 / speed / dt))
    s1 = np.arange(n1 + 1) * speed * dt
    s2 = np.arange(n2 + 1) * speed * dt
    p = np.r_[np.c_[s1, 0 * s1, 0 * s1], np.c_[0.3 + 0 * s2, s2, 0 * s2]]
    t1 = 2.0 + np.arange(n1 + 1) * dt
    t = np.r_[t1, t1[-1] + 20.0 + np.arange(n2 + 1) * dt]
    return SimpleNamespace(seam_p=p, seam_time=t, T_S_T1=angles.T_S_T1(),
                           length=s1[-1] + s2[-1])


def test_weld_summary_speed_length_and_angles():
    w = weld_summary(_plan(0.008, TorchAngles(travel=np.deg2rad(10.0), work=np.deg2rad(5.0))))
    assert w["seam_length_mm"] == pytest.approx(150.0, rel=1e-9)  # the air move not counted
    assert w["speed_mm_s"]["median"] == pytest.approx(8.0, rel=1e-9)
    assert w["speed_mm_s"]["max"] == pytest.approx(8.0, rel=1e-9)
    assert w["warnings"] == []
    # the downhand attitude of planning.downhand: travel and work angles read back
    assert w["torch_deg"]["travel"] == pytest.approx(10.0, abs=1e-9)
    assert w["torch_deg"]["work"] == pytest.approx(5.0, abs=1e-9)
    a = TorchAngles(travel=np.deg2rad(10.0), work=np.deg2rad(5.0)).T_S_T1()[:3, 2]
    assert w["torch_deg"]["from_normal"] == pytest.approx(
        np.rad2deg(np.arccos(-a[2])), abs=1e-9)
    assert torch_angles_deg(TorchAngles(work=np.deg2rad(7.0)).T_S_T1())["work"] == \
        pytest.approx(7.0, abs=1e-9)


@pytest.mark.parametrize("speed_mm_s, warned", [(1.0, True), (2.5, False), (16.0, False),
                                                (29.0, False), (40.0, True), (472.0, True)])
def test_speed_outside_arc_welding_is_warned(speed_mm_s, warned):
    plan = _plan(speed_mm_s * 1e-3)
    w = weld_summary(plan)
    length_mm = 1e3 * plan.length
    assert w["seam_length_mm"] == pytest.approx(length_mm, rel=1e-9)
    assert bool(w["warnings"]) == warned
    assert (speed_warning(speed_mm_s) is not None) == warned
    md = report_markdown({"scene": "s", "passed": True, "checks": [], "metrics": {},
                          "weld": w})
    head = md.split("## Checks")[0]
    assert f"weld speed: {speed_mm_s:.3g} mm/s" in head
    assert f"seam length welded: {length_mm:.1f} mm" in head
    assert ("**warning:** weld speed" in head) == warned


def test_scene_check_warns_of_the_helix_speed(capsys):
    """The helix scene's 472 mm/s is valid but warned (stderr, and ``warnings`` in --json);
    seam 2's 16 mm/s is not."""
    assert main(["scene", "check", "my2019_fdv8_helix", "--json"]) == 0
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert len(d["warnings"]) == 1 and "472 mm/s" in d["warnings"][0]
    assert "2-30 mm/s" in cap.err
    assert main(["scene", "check", "zhang2012_seam2"]) == 0
    cap = capsys.readouterr()
    assert ": valid\n" in cap.out and "warning" not in cap.err


def _report(checks=(), collisions=(), failure=None):
    rep = {"scene": "s", "passed": False,
           "checks": [{"name": n, "passed": False, "value": 1.0, "limit": 0.0, "unit": "mm",
                       "worst_time_s": t, "detail": d} for n, t, d in checks],
           "metrics": {"collisions": [{"geoms": list(g), "time_s": t, "depth_mm": 1.0}
                                      for g, t in collisions]}}
    if failure:
        rep["failure"] = failure
    return rep


def test_remedy_of_a_collision_in_the_start_pose_is_the_placement_search():
    rep = _report(checks=[("collisions", 0.0, "body:r2/link1 / pipe/ext_start")],
                  collisions=[(("body:r2/link1#48", "pipe/ext_start"), 0.0)])
    hints = cells.get("zhang2012").remedy_hints
    got = remedies(rep, "scenes/big_pipe.toml", hints)
    assert "start pose" in got[0]
    assert "dualweld sweep --search scenes/big_pipe.toml --out placement_search" in got[0]


def test_remedy_of_the_torch_on_the_positioner_table_names_the_key():
    rep = _report(checks=[("collisions", 1.31, "torch/nozzle / positioner/table")],
                  collisions=[(("torch/nozzle", "positioner/table"), 1.31)])
    got = remedies(rep, "x.toml", cells.get("my2019_positioner").remedy_hints)
    assert got[0].startswith("the torch reaches the positioner table")
    assert "[workpiece] part_xyz_mm" in got[0]
    assert not any("start pose" in g for g in got)


def test_remedies_of_speed_and_plan_failures_and_none_when_passed():
    assert remedies({"passed": True, "checks": [], "metrics": {}}, "x.toml") == []
    got = remedies(_report(checks=[("joint_speed", 30.0, "")]), "x.toml")
    assert got == [got[0]] and "[weld] speed_mm_s" in got[0]
    fail = {"time_s": 0.0, "segment": "approach", "cause": "reach", "robot": "r1",
            "detail": "out of reach"}
    got = remedies(_report(failure=fail), "a.toml", cells.get("zhang2012").remedy_hints)
    assert "dualweld sweep --search a.toml" in got[0] and "approach" in got[0]


def test_report_md_writes_a_check_whose_value_is_not_finite(tmp_path):
    """report.json keeps inf / NaN as strings; report.md must still be written (a weave whose
    wavelength could not be measured once made the whole run an internal error)."""
    from dualweld_sim.report.summary import report_markdown

    rep = {"scene": "s", "passed": False, "failed_checks": ["weave_wavelength"],
           "checks": [{"name": "weave_wavelength", "passed": False, "value": "inf",
                       "limit": 0.02, "unit": "ratio", "worst_time_s": 1.5, "detail": "d"}],
           "metrics": {}}
    text = report_markdown(rep, {})
    assert "| weave_wavelength | **FAIL** | inf | 0.02 | ratio | 1.50 | d |" in text
