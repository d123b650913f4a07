"""Issue 18, items 8-10: scene check accepts exactly what run can run; NaN / inf in meshes, scan
CSVs and URDFs refused naming the file; results independent of the BLAS thread count."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from dualweld_sim import scene
from dualweld_sim.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"
MODELS = ROOT / "models"


def _variant(tmp_path: Path, name: str, old: str, new: str) -> Path:
    """A copy of a bundled scene with ``old`` replaced by ``new`` (next to a copy of the
    bundled data, so relative file names resolve)."""
    text = (SCENES / f"{name}.toml").read_text(encoding="utf-8")
    assert old in text, old
    d = tmp_path / "scenes"
    d.mkdir(exist_ok=True)
    for csv in SCENES.glob("*.csv"):
        (d / csv.name).write_bytes(csv.read_bytes())
    if not (tmp_path / "models").exists():
        (tmp_path / "models").symlink_to(MODELS)
    p = d / f"{name}_variant.toml"
    p.write_text(text.replace(old, new, 1), encoding="utf-8")
    return p


def _line(p: Path, needle: str) -> int:
    return next(i for i, ln in enumerate(p.read_text().splitlines(), 1) if ln.startswith(needle))


# ----------------------------------------------------------------------------- item 8: steps
@pytest.mark.parametrize("name, old, new, dt, ts, choices", [
    ("zhang2012_seam2", "dt_s = 0.01", "dt_s = 0.005", 0.005, 0.002, "dt_s = 0.004 or 0.006"),
    ("zhang2012_seam2", "timestep_s = 0.002", "timestep_s = 0.003", 0.01, 0.003,
     "dt_s = 0.009 or 0.012"),
    ("my2019_fdv8_helix", "timestep_s = 0.002", "timestep_s = 0.004", 0.01, 0.004,
     "dt_s = 0.008 or 0.012"),
])
def test_a_plan_step_not_a_whole_number_of_timesteps_is_refused_at_read(
        tmp_path, name, old, new, dt, ts, choices):
    p = _variant(tmp_path, name, old, new)
    with pytest.raises(InputError) as exc:
        scene.read(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p.name}:{_line(p, 'dt_s')}: [motion] ")
    assert f"dt_s = {dt:g} must be a whole multiple of [sim] timestep_s = {ts:g} " \
           f"(line {_line(p, 'timestep_s')})" in msg
    assert choices in msg
    # the choices offered are accepted
    offered = re.search(r"for this timestep_s, dt_s = ([0-9.]+) or ([0-9.]+)", msg).groups()
    for alt in offered:
        q = p.with_name(f"alt_{alt}.toml")
        q.write_text(re.sub(r"^dt_s = .*$", f"dt_s = {alt}", p.read_text(), flags=re.M))
        scene.read(q)


def test_scene_check_of_a_bad_step_exits_2_naming_the_keys(tmp_path):
    p = _variant(tmp_path, "zhang2012_seam2", "dt_s = 0.01", "dt_s = 0.005")
    r = subprocess.run([sys.executable, "-m", "dualweld_sim.cli", "scene", "check", str(p)],
                       capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 2, r.stderr
    assert "dt_s = 0.005 must be a whole multiple of [sim] timestep_s = 0.002" in r.stderr


@pytest.fixture(scope="module")
def seam2_model():
    """The seam-2 cell's compiled model and its planned joints' names."""
    from dualweld_sim import cells

    task = scene.load(SCENES / "zhang2012_seam2.toml")
    kind = cells.get(task.cell)
    return kind.build_model(task).model, kind.joints(task).names


@pytest.mark.parametrize("dt, ts, ok", [(0.01, 0.002, True), (0.006, 0.002, True),
                                        (0.005, 0.002, False), (0.01, 0.003, False),
                                        (0.01, 0.004, False), (0.012, 0.004, True),
                                        (0.001, 0.001, True), (0.0005, 0.001, False)])
def test_the_read_rule_is_the_simulations_rule(tmp_path, seam2_model, dt, ts, ok):
    """The envelope accepts a (dt_s, timestep_s) pair exactly when the servo can hold the plan
    on a model of that timestep."""
    from dualweld_sim.sim.simulate import servo_inputs

    p = _variant(tmp_path, "zhang2012_seam2", "dt_s = 0.01", f"dt_s = {dt}")
    p.write_text(p.read_text().replace("timestep_s = 0.002", f"timestep_s = {ts}"))
    model, names = seam2_model
    model.opt.timestep = ts
    t, q = np.arange(3) * dt, np.zeros((3, len(names)))
    if ok:
        assert scene.read(p)[1].fields["timestep"] == ts
        assert servo_inputs(model, names, t, q).sub == round(dt / ts)
    else:
        with pytest.raises(InputError, match="whole multiple"):
            scene.read(p)
        with pytest.raises(ValueError, match="not a multiple"):
            servo_inputs(model, names, t, q)


# ----------------------------------------------------------------------------- item 8: floor
FLOOR_PED = "floor_z_mm = -1300.0\npedestal_height_mm = 1300.0"


def test_a_floor_above_robot_1s_pedestal_is_refused_at_read_naming_the_key(tmp_path):
    p = _variant(tmp_path, "zhang2012_seam2", FLOOR_PED, "floor_z_mm = 500")
    with pytest.raises(InputError) as exc:
        scene.read(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p.name}:{_line(p, 'floor_z_mm')}: [robots] floor_z_mm")
    assert "at least 600 mm (give floor_z_mm below -600)" in msg


def test_the_floor_and_the_pedestal_must_agree_at_read(tmp_path):
    p = _variant(tmp_path, "zhang2012_seam2", "floor_z_mm = -1300.0", "floor_z_mm = 500")
    with pytest.raises(InputError) as exc:
        scene.read(p)
    assert str(exc.value).startswith(f"{p.name}:{_line(p, 'pedestal_height_mm')}: [robots] "
                                     "pedestal_height_mm = 1300 disagrees with floor_z_mm = 500")


@pytest.mark.parametrize("given, floor_z", [("floor_z_mm = -1000.0", -1.0),
                                            ("pedestal_height_mm = 1200.0", -1.2),
                                            ("floor_z_mm = -601.0", -0.601)])
def test_one_of_floor_and_pedestal_gives_the_other_and_the_model_builds(tmp_path, given,
                                                                        floor_z):
    """What read accepts, the cell's model takes (the run used to refuse floor_z alone)."""
    from dualweld_sim import cells

    task = scene.load(_variant(tmp_path, "zhang2012_seam2", FLOOR_PED, given))
    assert task.floor_z == pytest.approx(floor_z, abs=1e-12)
    assert task.pedestal_height == pytest.approx(-floor_z, abs=1e-12)
    cm = cells.get(task.cell).build_model(task)
    assert cm.model.nbody > 10


def test_a_floor_too_high_for_robot_2_is_refused_at_read(tmp_path):
    """R2 given 800 mm below R1 over the 1300 mm floor: its pedestal would be 500 mm."""
    cal = 'calibration = "zhang2012_calibration.csv"'
    p = _variant(tmp_path, "zhang2012_seam2", cal,
                 "T_R1_R2_xyz_mm = [1700, 1650, -800]\nT_R1_R2_rpy_deg = [0, 0, -90]")
    text = p.read_text()
    text = re.sub(r"^tool[12]_mm = .*$", "", text, flags=re.M)
    p.write_text(text)
    with pytest.raises(InputError) as exc:
        scene.read(p)
    assert str(exc.value).startswith(f"{p.name}:{_line(p, 'T_R1_R2_xyz_mm')}: [robots] "
                                     "T_R1_R2_xyz_mm: robot 2's base frame is only 500.0 mm")


def test_dangling_link_as_out_is_refused_before_work(tmp_path):
    out = tmp_path / "out"
    out.symlink_to(tmp_path / "nowhere")
    r = subprocess.run([sys.executable, "-m", "dualweld_sim.cli", "run", "zhang2012_seam2",
                        "--out", str(out), "--no-video", "--no-plots"], capture_output=True,
                       text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 2
    assert "does not exist" in r.stderr and "planning" not in r.stdout.lower()
    assert not (tmp_path / "nowhere").exists()


# ----------------------------------------------------------------------------- item 9: meshes
def _bad_box(path: Path, value: float) -> Path:
    m = trimesh.creation.box((0.1, 0.1, 0.1))
    V = m.vertices.copy()
    V[3, 1] = value
    with np.errstate(invalid="ignore"):
        trimesh.Trimesh(V, m.faces, process=False).export(path)
    return path


@pytest.mark.parametrize("ext", ["stl", "obj", "ply"])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_a_non_finite_mesh_vertex_is_refused_naming_the_file(tmp_path, ext, value):
    from dualweld_sim.sim.mesh_workpiece import load_workpiece

    p = _bad_box(tmp_path / f"part.{ext}", value)
    with pytest.raises(InputError, match=re.escape(str(p)) + r": vertex \d+ is .*(nan|inf)"):
        load_workpiece(p)


@pytest.mark.parametrize("name", ["zhang2012_tee_saddle", "fdv8_tee_saddle"])
def test_both_cells_load_their_meshes_at_scene_check(tmp_path, name):
    """A NaN vertex in the branch mesh: scene check (load) refuses it, naming the file."""
    good = scene.load(SCENES / f"{name}.toml")
    assert len(good.parts.meshes) == 2
    assert all(m.is_watertight for m in good.parts.meshes)
    src = trimesh.load(MODELS / "workpieces" / "tee_branch.stl", process=False)
    V = src.vertices.copy()
    V[7, 2] = np.nan
    bad = tmp_path / "bad_branch.stl"
    with np.errstate(invalid="ignore"):
        trimesh.Trimesh(V, src.faces, process=False).export(bad)
    p = _variant(tmp_path, name, '"../models/workpieces/tee_branch.stl"', f'"{bad}"')
    with pytest.raises(InputError, match=r"\[workpiece\] parts: .*bad_branch\.stl: vertex 7"):
        scene.load(p)


def test_loading_unprocessed_then_processing_keeps_the_bundled_meshes(tmp_path):
    """The finiteness check sees the file's vertices; the mesh is then what trimesh's load
    with processing gives (vertices and faces to the bit)."""
    from dualweld_sim.sim.mesh_workpiece import load_workpiece

    for f in sorted((MODELS / "workpieces").glob("*.stl")):
        ref = trimesh.load(f, force="mesh", process=True)
        m = load_workpiece(f, fix_normals=False)
        ref.merge_vertices()
        ref.update_faces(ref.nondegenerate_faces())
        ref.remove_unreferenced_vertices()
        assert np.array_equal(m.vertices, ref.vertices) and np.array_equal(m.faces, ref.faces)


# ----------------------------------------------------------------------------- item 9: scan CSV
@pytest.mark.parametrize("cell, match", [
    ("nan", r"line 3, column y_mm: 'nan' is not a finite number"),
    ("inf", r"line 3, column y_mm: 'inf' is not a finite number"),
    ("1e300", r"line 3, column y_mm: '1e300' mm is beyond 100000 mm"),
])
def test_a_non_finite_or_absurd_scan_value_is_refused_naming_file_and_line(tmp_path, cell,
                                                                          match):
    from dualweld_sim.seams.polyline import read_points_csv

    p = tmp_path / "scan.csv"
    p.write_text(f"x_mm,y_mm,z_mm\n0,0,0\n1,{cell},0\n2,0,0\n")
    with pytest.raises(InputError, match=re.escape(str(p)) + ": " + match):
        read_points_csv(p)


def test_a_normal_too_large_to_normalise_is_refused(tmp_path):
    from dualweld_sim.seams.polyline import read_points_csv

    p = tmp_path / "scan.csv"
    p.write_text("x_mm,y_mm,z_mm,nx,ny,nz\n0,0,0,0,0,1\n1,0,0,1e200,1e200,0\n2,0,0,0,0,1\n")
    with pytest.raises(InputError, match=re.escape(str(p)) + ": line 3: normal"):
        read_points_csv(p)


# ----------------------------------------------------------------------------- item 9: URDF
URDF = MODELS / "ur5e" / "ur5e.urdf"


@pytest.mark.parametrize("old, new, where", [
    ('<origin xyz="0 0 0" rpy="0 0 0"/>', '<origin xyz="0 nan 0" rpy="0 0 0"/>',
     "joint 'shoulder_pan_joint' <origin>"),
    ('lower="-6.283185307179586"', 'lower="-inf"', "joint 'shoulder_pan_joint' <limit lower>"),
    ('velocity="3.141592653589793"', 'velocity="inf"',
     "joint 'shoulder_pan_joint' <limit velocity>"),
    ('<mass value="3.761"/>', '<mass value="nan"/>', "link 'shoulder_link' <inertial> <mass>"),
    ('iyy="0.0074739"', 'iyy="NaN"', "link 'shoulder_link' <inertial> <inertia>"),
    ('<origin xyz="0 -0.00193 0.13689"', '<origin xyz="0 -0.00193 inf"',
     "link 'shoulder_link' <inertial> <origin>"),
])
def test_a_non_finite_urdf_value_is_refused_naming_file_and_element(tmp_path, old, new, where):
    from dualweld_sim.robots.urdf import load_robot, parse_chain
    from dualweld_sim.robots.urdf_mjcf import urdf_to_mjcf

    text = URDF.read_text()
    assert old in text
    p = tmp_path / "bad.urdf"
    p.write_text(text.replace(old, new, 1))
    for load in (parse_chain, load_robot):
        with pytest.raises(InputError, match=re.escape(f"URDF 'bad.urdf': {where} has a NaN "
                                                       "or infinite value")):
            with np.errstate(invalid="ignore"):
                load(p)
    # the MuJoCo conversion checks the file line by line first (robots/description.py): the
    # same element, with its line and the offending attribute
    *head, last = where.split(" <")
    tag, _, attr = last.rstrip(">").partition(" ")
    pattern = (r"bad\.urdf:(\d+): " + re.escape(" <".join(head)) + " <" + tag
               + (f' {attr}="[^"]*"' if attr else ' [^>]*') + "> has a NaN or infinite value")
    with pytest.raises(InputError, match=pattern) as exc:
        urdf_to_mjcf(p)
    line = int(re.search(pattern, str(exc.value)).group(1))
    assert new.split()[-1].rstrip('"/>') in p.read_text().splitlines()[line - 1]


# ----------------------------------------------------------------------------- item 10: threads
_PROBE = """
import hashlib, numpy as np
from dualweld_sim import scene
task = scene.load("zhang2012_tee_scan")
h = hashlib.sha256()
for k in range(1, len(task.seam) + 1):
    pc = task.seam.piece(k)
    u = np.linspace(*pc.u_range, 2001)
    h.update(np.ascontiguousarray(pc.point(u)).tobytes())
    h.update(np.ascontiguousarray(pc.normal(u)).tobytes())
print(h.hexdigest())
"""


def _probe(threads: int) -> str:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": str(threads)}
    r = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                       env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def test_the_scan_seam_is_the_same_to_the_bit_with_one_or_two_blas_threads():
    """The smoothing spline of the tee scan (Cholesky, eigh, triangular solves) gave bits that
    depended on OPENBLAS_NUM_THREADS; now the same seam, point and normal, byte for byte."""
    a, b = _probe(1), _probe(2)
    assert len(a) == 64 and a == b


def test_the_blas_thread_counts_are_restored():
    from dualweld_sim.seams.blas_threads import _controls, _loaded_openblas, single_blas_thread

    found = [c for c in (_controls(p) for p in _loaded_openblas()) if c is not None]
    assert found, "no OpenBLAS thread control found"
    before = [get() for get, _ in found]
    with single_blas_thread():
        assert [get() for get, _ in found] == [1] * len(found)
        with single_blas_thread():
            assert [get() for get, _ in found] == [1] * len(found)
    assert [get() for get, _ in found] == before


@pytest.mark.parametrize("key, value", [("width", 961), ("height", 541)])
def test_an_odd_video_size_is_refused_at_read(tmp_path, key, value):
    """The video writer takes even sizes only; an odd one was refused after the simulation."""
    old = {"width": "width = 960", "height": "height = 540"}[key]
    p = _variant(tmp_path, "zhang2012_seam2", old, f"{key} = {value}")
    with pytest.raises(InputError) as exc:
        scene.read(p)
    assert str(exc.value) == (f"{p.name}:{_line(p, key)}: [output] {key} = {value} must be even "
                              f"(H.264 video): {value - 1} or {value + 1}")


def test_mitre_angles_that_make_no_mitred_bend_are_refused_at_read(tmp_path):
    """[10, 45, 75] increase inside (0, 90) but the sections' axes do not meet on the mitre
    planes: the cell's model refused it, after scene check had passed it."""
    p = _variant(tmp_path, "zhang2012_seam2", "mitre_angles_deg = [15.0, 45.0, 75.0]",
                 "mitre_angles_deg = [10.0, 45.0, 75.0]")
    with pytest.raises(InputError) as exc:
        scene.read(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p.name}:{_line(p, 'mitre_angles_deg')}: [workpiece] "
                          "mitre_angles_deg = [10.0, 45.0, 75.0]: ")
    assert "do not make a mitred bend" in msg and "with 3 mitres they are [" in msg


def test_a_face_past_the_vertex_list_is_refused(tmp_path):
    """A PLY face naming vertex 99 of 4 (found by scripts/fuzz_inputs.py: was IndexError,
    exit 3)."""
    from dualweld_sim.sim.mesh_workpiece import load_workpiece

    p = tmp_path / "bad.ply"
    p.write_text("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                 "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
                 "end_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 99\n")
    with pytest.raises(InputError, match=r"bad.ply: triangle 1 uses vertex \[0, 1, 99\], but the "
                                         r"file has 4 vertices"):
        load_workpiece(p)
