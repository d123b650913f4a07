"""Seams from geometry welded by the two-robot cell: the mesh workpiece scenes (issue 7).

One run of the tee saddle scene (module fixture, no video) must pass every check with the downhand
and torch-angle deviations inside the scene's limits; the pieces of a split seam must join end to
start and cover the whole loop; the mesh cell must carry the parts as the body ``pipe`` with the
clearance settings of every other collision geom; bad keys are refused (more cases in
test_bad_input.py). The polyline (scan) and mesh-edge (bracket) scenes run and pass too.
"""
from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from dualweld_sim import scene as scene_mod
from dualweld_sim import transforms as tf
from dualweld_sim.cli import main
from dualweld_sim.errors import InputError
from dualweld_sim.seams.base import resample_arclength
from dualweld_sim.seams.from_scene import MeshPartsSpec, SceneSeam, SeamSpec, build_seam
from dualweld_sim.seams.saddle import SaddleSeam

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"
WORKPIECES = ROOT / "models" / "workpieces"
SADDLE = SCENES / "zhang2012_tee_saddle.toml"
SCAN = SCENES / "zhang2012_tee_scan.toml"
BRACKET = SCENES / "zhang2012_bracket_edge.toml"


@pytest.fixture(scope="module")
def saddle_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tee_saddle")
    code = main(["run", str(SADDLE), "--out", str(out), "--no-video"])
    return code, json.loads((out / "report.json").read_text()), scene_mod.load(SADDLE)


def test_the_tee_saddle_is_welded_downhand_and_passes_every_check(saddle_run):
    code, rep, sc = saddle_run
    assert code == 0 and rep["passed"], rep["failed_checks"]
    m, lim = rep["metrics"], sc.limits
    assert m["max_downhand_deviation_deg"] <= np.rad2deg(lim.max_downhand_deviation)
    assert m["max_torch_angle_deviation_deg"] <= np.rad2deg(lim.max_torch_angle_deviation)
    assert m["max_planned_seam_deviation_mm"] <= lim.max_planned_seam_deviation * 1e3
    assert m["max_seam_deviation_mm"] <= lim.max_seam_deviation * 1e3
    assert m["min_clearance_mm"] >= lim.min_clearance * 1e3
    assert m["collisions"] == []
    checks = {c["name"]: c for c in rep["checks"]}
    # the part is the body "pipe": the torch-to-part and robot-to-part clearances are checked
    assert {"clearance_torch_pipe", "clearance_robot_pipe", "downhand_deviation",
            "torch_angle_deviation", "joint_speed", "joint_range"} <= set(checks)
    assert all(c["passed"] for c in checks.values())


def test_both_pieces_are_welded_with_a_return_between(saddle_run):
    _, rep, sc = saddle_run
    names = [s["name"] for s in rep["segments"]]
    assert sc.weld.arcs == (1, 2) and len(sc.seam.pieces) == 2
    for k in (1, 2):
        assert f"weld_arc{k}" in names
    assert names.index("weld_arc1") < names.index("return_before_arc2") < names.index("weld_arc2")
    weld = sum(s["t1"] - s["t0"] for s in rep["segments"] if s["welding"])
    # the whole loop at the scene's speed, plus the ramps at each piece's ends
    assert weld >= sc.seam.length / sc.weld.speed


@pytest.mark.parametrize("path", [SCAN, BRACKET], ids=["tee_scan", "bracket_edge"])
def test_the_scan_and_edge_loop_scenes_pass_too(path, tmp_path):
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--no-video"])
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    sc = scene_mod.load(path)
    assert code == 0 and rep["passed"], rep["failed_checks"]
    m = rep["metrics"]
    assert m["max_downhand_deviation_deg"] <= np.rad2deg(sc.limits.max_downhand_deviation)
    assert m["max_torch_angle_deviation_deg"] <= np.rad2deg(sc.limits.max_torch_angle_deviation)


def _check_pieces(seam: SceneSeam, whole_length: float, closed: bool) -> None:
    ends = [(p.point(np.array([0.0]))[0], p.point(np.array([1.0]))[0]) for p in seam.pieces]
    lengths = [resample_arclength(p, s_query=np.array([0.0, 1e9])).length for p in seam.pieces]
    for (_, end), (start, _) in zip(ends[:-1], ends[1:]):
        assert np.linalg.norm(end - start) < 1e-9
    if closed:
        assert np.linalg.norm(ends[-1][1] - ends[0][0]) < 1e-9
    assert sum(lengths) == pytest.approx(whole_length, rel=1e-6)
    assert np.ptp(lengths) < 1e-6 * whole_length          # equal pieces
    # consecutive pieces meet with the same tangent and normal (one smooth seam)
    for a, b in zip(seam.pieces[:-1], seam.pieces[1:]):
        fa = resample_arclength(a, s_query=np.array([1e9]))
        fb = resample_arclength(b, s_query=np.array([0.0]))
        assert np.allclose(fa.t, fb.t, atol=1e-5) and np.allclose(fa.n, fb.n, atol=1e-6)


@pytest.mark.parametrize("pieces", [1, 2, 3, 5])
def test_a_split_closed_seam_covers_the_loop_end_to_start(pieces):
    T = tf.from_xyz_rpy([0.1, -0.2, 0.3], [0.2, -0.1, 0.5])
    wp = MeshPartsSpec(parts=(), T_u_part=T)
    spec = SeamSpec("saddle", {"main_radius": 0.15, "branch_radius": 0.075}, pieces=pieces,
                    start_near=np.array([0.0, 0.075, 0.13]))
    seam = build_seam(spec, wp)
    whole = resample_arclength(SaddleSeam(0.15, 0.075, pose=T), s_query=np.array([0, 1e9]))
    _check_pieces(seam, whole.length, closed=True)
    # the loop starts where asked (theta = 90 deg: (0, r, sqrt(R^2 - r^2)) in the part frame)
    start = seam.piece(1).point(np.array([0.0]))[0]
    assert np.linalg.norm(start - (T[:3, :3] @ [0.0, 0.075, np.sqrt(0.15**2 - 0.075**2)]
                                   + T[:3, 3])) < 1e-4


def test_reversed_pieces_run_the_loop_the_other_way():
    wp = MeshPartsSpec(parts=())
    fwd = build_seam(SeamSpec("saddle", {"main_radius": 0.15, "branch_radius": 0.075},
                              pieces=2), wp)
    rev = build_seam(SeamSpec("saddle", {"main_radius": 0.15, "branch_radius": 0.075},
                              pieces=2, reverse=True), wp)
    _check_pieces(rev, fwd.length, closed=True)
    t_f = resample_arclength(fwd.piece(1), s_query=np.array([0.0])).t
    t_r = resample_arclength(rev.piece(1), s_query=np.array([0.0])).t
    assert np.allclose(t_f, -t_r, atol=1e-6)


def test_the_bundled_scenes_split_their_seams_end_to_start():
    for path in (SADDLE, SCAN, BRACKET):
        sc = scene_mod.load(path)
        assert sc.workpiece_type == "mesh" and sc.pipe is None
        assert sc.weld.arcs == tuple(range(1, len(sc.seam.pieces) + 1))
        _check_pieces(sc.seam, sc.seam.length, closed=sc.seam.closed)
    assert scene_mod.load(SCAN).seam_spec.type == "polyline"
    assert scene_mod.load(BRACKET).seam_spec.type == "mesh_edge"


def test_an_open_polyline_splits_from_its_start_to_its_end(tmp_path):
    pts = np.array([[0.01 * i, 0.002 * i ** 1.5, 0.0] for i in range(40)])
    csv = tmp_path / "open.csv"
    csv.write_text("x_mm,y_mm,z_mm,nx,ny,nz\n" + "".join(
        f"{x * 1e3},{y * 1e3},{z * 1e3},0,0,1\n" for x, y, z in pts))
    seam = build_seam(SeamSpec("polyline", {"csv": csv, "closed": False}, pieces=3),
                      MeshPartsSpec(parts=()))
    _check_pieces(seam, seam.base.length, closed=False)
    assert np.allclose(seam.piece(1).point(np.array([0.0]))[0], pts[0], atol=1e-12)
    assert np.allclose(seam.piece(3).point(np.array([1.0]))[0], pts[-1], atol=1e-12)


def test_mesh_intersection_and_analytic_saddle_agree_piece_by_piece():
    tee = MeshPartsSpec(parts=(WORKPIECES / "tee_main.stl", WORKPIECES / "tee_branch.stl"))
    start = np.array([0.075, 0.0, 0.15])
    a = build_seam(SeamSpec("saddle", {"main_radius": 0.15, "branch_radius": 0.075}, pieces=2,
                            start_near=start), tee)
    b = build_seam(SeamSpec("mesh_intersection", {"parts": (0, 1)}, pieces=2,
                            start_near=start), tee)
    assert b.length == pytest.approx(a.length, abs=1e-5)
    for k in (1, 2):
        pa = resample_arclength(a.piece(k), spacing=0.01)
        pb = resample_arclength(b.piece(k), s_query=pa.s)
        # the mesh loop starts at its vertex nearest the asked start (within a facet step)
        assert np.max(np.linalg.norm(pa.p - pb.p, axis=1)) < 2e-3
        assert np.max(tf.angle_between(pa.n, pb.n)) < np.deg2rad(1.0)


def test_the_mesh_cell_carries_the_parts_as_the_pipe_body():
    from dualweld_sim.pipeline import build_cell_model
    from dualweld_sim.cells.zhang2012.model import CLEARANCE_MARGIN

    sc = scene_mod.load(SADDLE)
    _, model = build_cell_model(sc)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "pipe")
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in geoms]
    hulls = [g for g, n in zip(geoms, names) if "/hull" in n]
    assert len(hulls) == 2 and sum(n.endswith("_visual") for n in names) == 2
    for g in hulls:
        assert model.geom_contype[g] and model.geom_margin[g] == 0.0
        assert model.geom_gap[g] == pytest.approx(CLEARANCE_MARGIN / 2)
    # an 8 mm steel wall over the tee's outer surface (caps included): ~70 kg
    area = np.pi * 0.3 * 0.8 + 2 * np.pi * 0.15 ** 2 + np.pi * 0.15 * 0.25 + np.pi * 0.075 ** 2
    assert model.body_mass[body] == pytest.approx(area * 0.008 * 7850, rel=0.04)
    # the jaws open to the main pipe's 300 mm section: inner faces 150 mm from the grip axis
    T = sc.T_E2_T2
    for jaw in ("gripper/jaw_a", "gripper/jaw_b"):
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, jaw)
        inner = abs((model.geom_pos[g] - T[:3, 3]) @ T[:3, 0]) - model.geom_size[g][0]
        assert inner == pytest.approx(0.15, abs=1e-4)


def test_the_grip_section_of_a_plate_edge():
    from dualweld_sim.seams.from_scene import load_parts
    from dualweld_sim.cells.zhang2012.model import grip_section

    mesh = load_parts(MeshPartsSpec(parts=(WORKPIECES / "bracket.stl",)))[0]
    # T2 4 mm inside the plate's -x edge, mid-thickness, jaws closing along z, palm outside
    R = np.column_stack([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]])
    half, palm = grip_section([mesh], tf.make(R, [-0.146, 0.0, -0.006]))
    assert half == pytest.approx(0.006, abs=1e-6) and palm == pytest.approx(0.004, abs=1e-6)
    with pytest.raises(InputError, match="not inside"):
        grip_section([mesh], tf.make(R, [-0.16, 0.0, -0.006]))


@pytest.mark.parametrize("edit, match", [
    (("pieces = 2", "pieces = 13"), r"pieces = 13 is outside \[1, 12\]"),
    (("pieces = 2", 'pieces = 2\nreverse = "yes"'), r'reverse must be true or false'),
    (("start_near_mm = [-66.61, 34.47, 145.99]", "start_near_mm = [0, 0]"),
     r"start_near_mm must be a list of 3 finite numbers"),
    (("branch_angle_deg = 90.0", "branch_angle_deg = 180.0"),
     r"branch_angle_deg = 180.0 is outside \[1, 179\]"),
    (("wall_mm = 8.0", "wall_mm = 0"), r"wall_mm = 0 is outside \[0.1, 10000\]"),
    (("scale = 1.0", "scale = 1.0\ngrip_diameter_mm = -3"),
     r"grip_diameter_mm = -3 is outside \[1, 10000\]"),
    (("pieces = 2", "pieces = 2\nloop = 1"), r'loop does not apply to type = "saddle"'),
])
def test_bad_geometry_seam_keys_are_refused_with_their_line(tmp_path, edit, match):
    text = SADDLE.read_text().replace('"zhang2012_calibration.csv"',
                                      json.dumps(str(SCENES / "zhang2012_calibration.csv")))
    text = text.replace('"../models/workpieces/', json.dumps(str(WORKPIECES))[:-1] + "/")
    assert edit[0] in text
    p = tmp_path / "bad.toml"
    p.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(InputError, match=match) as exc:
        scene_mod.load(p)
    key = edit[1].splitlines()[-1].split(" =")[0]
    line = 1 + next(i for i, ln in enumerate(p.read_text().splitlines())
                    if ln.startswith(key + " ="))
    assert f"bad.toml:{line}:" in str(exc.value)
