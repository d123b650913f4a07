"""`dualweld run` end to end on the bundled seam-2 scene (no video) and on a colliding cell."""
from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import mujoco
import numpy as np
import pytest

from dualweld_sim.cli import main

HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def seam2_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("seam2")
    code = main(["run", "--out", str(out), "--no-video", "--junit", str(out / "checks.xml")])
    return code, out


def test_seam2_passes_every_check_and_meets_the_targets(seam2_out):
    code, out = seam2_out
    rep = json.loads((out / "report.json").read_text())
    assert code == 0 and rep["passed"], rep["failed_checks"]
    m = rep["metrics"]
    assert m["max_planned_seam_deviation_mm"] <= 0.001
    assert m["max_seam_deviation_mm"] <= 0.5
    assert m["max_downhand_deviation_deg"] <= 0.1
    assert m["max_joint_speed_ratio"] <= 1.0
    assert m["collisions"] == []
    names = {c["name"] for c in rep["checks"]}
    assert {"collisions", "joint_range", "joint_speed", "joint_acceleration", "seam_deviation",
            "downhand_deviation", "torch_angle_deviation", "reach"} <= names
    for c in rep["checks"]:
        assert set(c) >= {"name", "passed", "value", "limit", "unit", "worst_time_s"}
    assert [j["name"] for j in rep["joints"]][:2] == ["r1/joint1", "r1/joint2"]
    assert {j["robot"] for j in rep["joints"]} == {"r1", "r2"}
    assert (out / "report.md").read_text().startswith("# dualweld run")
    # cycle time: the segments' durations by kind; the return between the arcs jerk-limited
    c = rep["cycle_time"]
    assert c["total_s"] == pytest.approx(rep["segments"][-1]["t1"], abs=1e-6)
    assert c["arc_on_s"] == pytest.approx(sum(s["t1"] - s["t0"] for s in rep["segments"]
                                              if s["welding"]), abs=1e-6)
    assert c["arc_on_s"] + c["air_s"] == pytest.approx(c["total_s"], abs=1e-6)
    ret = [s for s in c["segments"] if s["name"] == "return_before_arc2"]
    assert len(ret) == 1 and ret[0]["duration_s"] <= 4.5 and ret[0]["kind"] == "air"
    assert "## Cycle time" in (out / "report.md").read_text()
    assert "testcase" in (out / "checks.xml").read_text()
    for p in ("r1_displacement", "r1_velocity", "r1_acceleration", "r2_displacement",
              "r2_velocity", "r2_acceleration", "tool_paths"):
        assert (out / "plots" / f"{p}.png").stat().st_size > 1000
    tool = sorted(p.name for p in (out / ".dualweld").iterdir())
    assert tool[:2] == ["current", "gen-" + tool[1][4:]] and tool[2:] == ["lock"], tool
    assert os.readlink(out / ".dualweld" / "current") == tool[1]   # no generation left behind


def test_outputs_replay_in_plain_mujoco(seam2_out):
    """model.xml + trajectory.csv alone put the torch tip on the seam (seam.csv, work_frame)."""
    _, out = seam2_out
    model = mujoco.MjModel.from_xml_path(str(out / "model.xml"))
    with open(out / "trajectory.csv") as f:
        rows = list(csv.reader(f))
    header, traj = rows[0], np.array(rows[1:], dtype=float)
    seam = np.loadtxt(out / "seam.csv", delimiter=",", skiprows=1)
    assert header[0] == "t" and len(header) == 13
    t = traj[:, 0]
    d = mujoco.MjData(model)
    tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "torch_tip")
    wf = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "work_frame")
    for k in np.linspace(0, len(seam) - 1, 25).astype(int):
        i = int(np.argmin(np.abs(t - seam[k, 0])))
        assert abs(t[i] - seam[k, 0]) < 1e-9          # seam samples are trajectory samples
        for name, val in zip(header[1:], traj[i, 1:]):
            d.qpos[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT,
                                                        name)]] = val
        mujoco.mj_kinematics(model, d)
        p_world = d.site_xmat[wf].reshape(3, 3) @ seam[k, 1:4] + d.site_xpos[wf]
        # model.xml holds MuJoCo's printed precision (~6 digits): replay agrees to microns
        assert np.linalg.norm(d.site_xpos[tip] - p_world) < 1e-5
        n_world = d.site_xmat[wf].reshape(3, 3) @ seam[k, 4:7]
        assert n_world[2] > np.cos(np.deg2rad(0.01))                  # downhand


def test_seam2_report_leads_with_speed_length_and_torch_angles(seam2_out):
    """report.md opens with what an engineer asks first; the seam length is the scene's arcs
    (scene check's lengths, computed apart from the plan) and the speed its 16 mm/s."""
    from dualweld_sim import scene as scene_mod
    from dualweld_sim.scene_command import describe

    _, out = seam2_out
    rep = json.loads((out / "report.json").read_text())
    arcs = describe(scene_mod.load(None))["seam"]["arcs"]
    w = rep["weld"]
    assert w["seam_length_mm"] == pytest.approx(sum(a["length_mm"] for a in arcs), rel=2e-3)
    assert w["speed_mm_s"]["median"] == pytest.approx(16.0, rel=1e-3)
    assert w["speed_mm_s"]["max"] == pytest.approx(16.0, rel=1e-2)
    assert w["torch_deg"]["from_normal"] == pytest.approx(0.0, abs=1e-6) and not w["warnings"]
    md = (out / "report.md").read_text()
    head = md.split("## Checks")[0]
    assert "weld speed: 16 mm/s" in head and "seam length welded:" in head
    assert "torch axis: 0.0 deg from the seam normal" in head
    assert "Table-1" not in md and "rated joint speed" in md
    assert rep["remedies"] == []


def test_r2_too_close_fails_with_exit_1_and_names_the_geoms(tmp_path, capsys):
    code = main(["run", str(HERE / "scenes" / "r2_too_close.toml"), "--out", str(tmp_path),
                 "--no-video"])
    rep = json.loads((tmp_path / "report.json").read_text())
    assert code == 1 and not rep["passed"]
    assert "collisions" in rep["failed_checks"]
    geoms = {g for c in rep["metrics"]["collisions"] for g in c["geoms"]}
    assert any(g.startswith("body:r2/") or g.startswith("r2/") for g in geoms)
    cap = capsys.readouterr()
    assert "FAILED" in cap.out
    # the likely remedy (a collision in the start pose: search a placement), named in the
    # report and on stderr with the command to run
    assert "start pose" in rep["remedies"][0] and "dualweld sweep --search" in rep["remedies"][0]
    assert "likely remedy: " + rep["remedies"][0] in cap.err
    # and the sweep command that searches a placement for it
    scene_file = HERE / "scenes" / "r2_too_close.toml"
    assert f"hint: search a placement for it: dualweld sweep --search {scene_file} " \
        "--out search_r2_too_close" in cap.out
    md = (tmp_path / "report.md").read_text()
    assert md.index("## Likely remedy") < md.index("## Checks")


def test_bad_scene_exits_2_without_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    scenes = HERE.parent / "scenes"
    text = (scenes / "zhang2012_seam2.toml").read_text()
    text = text.replace('"zhang2012_calibration.csv"', f'"{scenes / "zhang2012_calibration.csv"}"')
    bad.write_text(text.replace("speed_mm_s", "sped_mm_s"))
    code = main(["run", str(bad), "--out", str(tmp_path / "o"), "--no-video"])
    err = capsys.readouterr().err
    assert code == 2
    assert "sped_mm_s" in err and "speed_mm_s" in err and "Traceback" not in err


@pytest.fixture(scope="module", params=["zhang2012_seam1", "zhang2012_seam3"])
def other_seam_out(request, tmp_path_factory):
    """Seams 1 and 3 with the placements of scripts/place_seam.py (docs/zhang2012.md)."""
    out = tmp_path_factory.mktemp(request.param)
    code = main(["run", str(HERE.parent / "scenes" / f"{request.param}.toml"), "--out", str(out),
                 "--no-video"])
    return code, out


def test_seams_1_and_3_pass_every_check_with_their_placements(other_seam_out):
    code, out = other_seam_out
    rep = json.loads((out / "report.json").read_text())
    assert code == 0 and rep["passed"], rep["failed_checks"]
    m = rep["metrics"]
    assert m["max_planned_seam_deviation_mm"] <= 0.001
    assert m["max_seam_deviation_mm"] <= 0.5
    assert m["max_downhand_deviation_deg"] <= 0.1
    assert m["max_torch_angle_deviation_deg"] <= 0.1
    assert m["min_clearance_mm"] >= 5.0
    assert m["max_joint_speed_ratio"] <= 1.0
    assert m["collisions"] == []
