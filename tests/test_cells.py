"""Every registered cell kind answers the envelope and the shared geometry tables the same way.

Parametrised over ``cells.names()``: a new cell kind gets these checks for free, and must ship
a bundled scene of its kind (whose mesh workpiece and saddle seam the geometry cases edit).
"""
from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from dualweld_sim import cells, robots, scene
from dualweld_sim.errors import InputError

REPO = Path(__file__).resolve().parents[1]
SCENES = sorted((REPO / "scenes").glob("*.toml"))


def _cell_of(p: Path) -> str:
    return tomllib.loads(p.read_text()).get("scene", {}).get("cell", "zhang2012")


def _example(kind: str, mesh: bool = False) -> Path:
    """A bundled scene of the kind (one with a mesh workpiece and a saddle seam if asked)."""
    for p in SCENES:
        d = tomllib.loads(p.read_text())
        if _cell_of(p) == kind and (not mesh or (d.get("workpiece", {}).get("type") == "mesh"
                                                 and d.get("seam", {}).get("type") == "saddle")):
            return p
    raise AssertionError(f"cell kind {kind!r} has no bundled scene"
                         + (" with a mesh workpiece and a saddle seam" if mesh else ""))


KINDS = cells.names()


def _edited(src: Path, tmp_path: Path, table: str, key: str, value: str | None) -> Path:
    """A copy of ``src`` in ``tmp_path`` with ``table.key`` set to the TOML ``value`` (None: the
    key removed), or added at the end of the table."""
    lines = src.read_text().splitlines()
    out, current, done = [], "", False
    for ln in lines:
        m = re.match(r"^\[([^\]]+)\]\s*(#.*)?$", ln.strip())
        if m:
            if current == table and not done and value is not None:
                out.append(f"{key} = {value}")
                done = True
            current = m.group(1)
        elif current == table and re.match(rf"^\s*{re.escape(key)}\s*=", ln):
            if value is not None:
                out.append(f"{key} = {value}")
            done = True
            continue
        out.append(ln)
    if not done and value is not None:
        if current != table:
            out.append(f"[{table}]")
        out.append(f"{key} = {value}")
    # a copy out of the bundled scenes' folder: its data files are found among the bundled ones
    p = tmp_path / f"edit{len(list(tmp_path.glob('edit*.toml')))}_{src.name}"
    p.write_text("\n".join(out) + "\n")
    return p


@pytest.fixture
def edit(tmp_path):
    def make(src: Path, table: str, key: str, value: str | None) -> Path:
        return _edited(src, tmp_path, table, key, value)

    return make


def _refused(p: Path) -> str:
    with pytest.raises(InputError) as e:
        scene.load(p)
    return str(e.value)


def test_every_kind_is_registered_and_named():
    assert set(KINDS) >= {"zhang2012", "my2019_positioner"}
    for k in KINDS:
        assert cells.get(k).name == k
    with pytest.raises(InputError, match="available cells"):
        cells.get("no_such_cell")


@pytest.mark.parametrize("kind", KINDS)
def test_example_scene_loads_builds_and_names_its_joints(kind):
    sc = scene.load(_example(kind))
    assert sc.cell == kind
    k = cells.get(kind)
    cm = k.build_model(sc)
    js = k.joints(sc)
    names = [cm.model.joint(i).name for i in range(cm.model.njnt)]
    assert set(js.names) <= set(names)
    assert js.lower.shape == js.upper.shape == js.max_speed.shape == js.max_accel.shape \
        == (len(js.names),)
    assert np.all(js.lower < js.upper) and np.all(js.max_speed > 0) and np.all(js.max_accel > 0)
    d = k.describe(sc)
    assert {"robots", "workpiece", "seam"} <= set(d)


# ------------------------------------------------------------------ the drift cases, per kind
@pytest.mark.parametrize("kind", KINDS)
def test_name_with_a_tab_is_refused(kind, edit):
    msg = _refused(edit(_example(kind), "scene", "name", '"seam\\t2"'))
    assert "[scene] name must be a non-empty line" in msg and "control characters" in msg


@pytest.mark.parametrize("kind", KINDS)
def test_fractional_width_is_refused(kind, edit):
    msg = _refused(edit(_example(kind), "output", "width", "960.5"))
    assert "[output] width must be an integer, got 960.5" in msg


@pytest.mark.parametrize("kind", KINDS)
def test_misspelt_keys_and_names_get_did_you_mean(kind, edit):
    msg = _refused(edit(_example(kind), "limits", "min_clearence_mm", "5.0"))
    assert 'did you mean "min_clearance_mm"?' in msg
    msg = _refused(edit(_example(kind, mesh=True), "workpiece", "type", '"meshh"'))
    assert 'unknown workpiece type "meshh"; did you mean "mesh"?' in msg


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("key,value", [("max_seam_deviation_mm", "5000.0"),
                                       ("max_downhand_deviation_deg", "500.0"),
                                       ("min_clearance_mm", "2000.0")])
def test_limits_are_bounded_above(kind, key, value, edit):
    msg = _refused(edit(_example(kind), "limits", key, value))
    assert f"[limits] {key} = {value.rstrip('0').rstrip('.')}" in msg.replace(".0 is", " is")


@pytest.mark.parametrize("kind", KINDS)
def test_envelope_reads_to_the_same_values(kind, edit):
    """The same [limits], [output] and [sim] text gives the same values in every cell."""
    p = _example(kind)
    for key, val in (("max_seam_deviation_mm", "0.25"), ("min_clearance_mm", "7.5")):
        p = edit(p, "limits", key, val)
    p = edit(edit(p, "output", "width", "640"), "sim", "timestep_s", "0.001")
    sc = scene.load(p)
    assert sc.limits.max_seam_deviation == pytest.approx(0.25e-3, rel=1e-15)
    assert sc.limits.min_clearance == pytest.approx(7.5e-3, rel=1e-15)
    assert sc.output.width == 640 and sc.timestep == 0.001


@pytest.mark.parametrize("kind", KINDS)
def test_seam_parts_count_from_zero(kind, edit):
    src = _example(kind, mesh=True)
    p = edit(src, "seam", "type", '"mesh_intersection"')
    for k in ("main_radius_mm", "branch_radius_mm", "branch_offset_mm", "branch_angle_deg",
              "start_near_mm", "start_deg", "pieces"):
        p = edit(p, "seam", k, None)
    ok = edit(p, "seam", "parts", "[0, 1]")
    assert scene.load(ok).seam is not None
    msg = _refused(edit(p, "seam", "parts", "[1, 2]"))
    assert "parts must be two different indices into [workpiece] parts (0..1), got [1, 2]" in msg


@pytest.mark.parametrize("kind", KINDS)
def test_saddle_start_as_angle_or_point(kind, edit):
    """start_deg (theta round the branch) and start_near_mm (a point in the part frame) pick
    the same start in every cell; both at once are refused."""
    src = _example(kind, mesh=True)
    base = edit(edit(edit(src, "seam", "start_near_mm", None), "seam", "start_deg", None),
                "seam", "pieces", None)
    theta = 2.2
    by_angle = edit(base, "seam", "start_deg", repr(float(np.rad2deg(theta))))
    # the saddle's point at theta, in the part frame (main pipe 150 mm, branch 75 mm)
    R, r = 150.0, 75.0
    pt = [r * np.cos(theta), r * np.sin(theta), np.sqrt(R * R - (r * np.sin(theta)) ** 2)]
    by_point = edit(base, "seam", "start_near_mm", "[" + ", ".join(repr(float(v)) for v in pt) + "]")
    a, b = scene.load(by_angle), scene.load(by_point)
    start = {}
    for name, sc in (("angle", a), ("point", b)):
        start[name] = _start_point(sc)
    assert np.linalg.norm(start["angle"] - start["point"]) < 2e-5  # m: 20 um (dense grid)
    both = edit(by_angle, "seam", "start_near_mm", "[0.0, 0.0, 150.0]")
    assert "give either start_deg or start_near_mm" in _refused(both)


def _start_point(sc) -> np.ndarray:
    """The seam's first point in the part frame (m)."""
    if sc.cell == "zhang2012":
        p_u = sc.seam.point(np.array([0.0]))[0]
        T = sc.parts.T_u_part
    else:
        from dualweld_sim.cells.my2019_positioner.planner import geometry_seam

        s = geometry_seam(sc)
        p_u = s.point(np.array([s.u_range[0]]))[0]
        T = sc.parts.T_u_part
    return T[:3, :3].T @ (p_u - T[:3, 3])


# ------------------------------------------------------------------ one source for each name
def test_positioners_are_defined_once():
    pkg = REPO / "dualweld_sim"
    defs = []
    for f in pkg.rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and
                                                    t.id == "POSITIONERS" for t in node.targets):
                defs.append(f.relative_to(pkg))
    assert len(defs) == 1, defs


def test_robots_registry_knows_every_robot_of_every_cell():
    assert {"zhang2012_arm", "fdv8"} <= set(robots.names())
    assert robots.get("fdv8").n == 6
    # the positioner cell's robot: the FD-V8, or any 6-axis arm with a torch on its flange
    assert set(robots.names(cell="my2019_positioner")) == {"fdv8"} | set(
        robots.names(cell="zhang2012"))
    assert "fdv8" not in robots.names(cell="zhang2012")


@pytest.mark.parametrize("kind", KINDS)
def test_scene_check_names_its_models_and_fails_when_one_is_missing(kind, tmp_path, monkeypatch,
                                                                   capsys):
    from dualweld_sim import resources
    from dualweld_sim.cli import main

    src = _example(kind)
    assert main(["scene", "check", str(src), "--json"]) == 0
    import json

    models = json.loads(capsys.readouterr().out)["models"]
    assert models and all(Path(m).is_file() for m in models)
    monkeypatch.setattr(resources, "models_dir", lambda: tmp_path / "no_models")
    assert main(["scene", "check", str(src)]) == 2
    err = capsys.readouterr().err
    assert "is missing" in err and Path(models[0]).name in err


@pytest.mark.parametrize("kind", KINDS)
def test_a_key_in_the_wrong_table_says_where_it_belongs(kind, edit):
    """e.g. [clik] dt_s of an older positioner scene: the plan step is [motion] dt_s now."""
    msg = _refused(edit(_example(kind), "output", "timestep_s", "0.002"))
    assert '[output] unknown key "timestep_s"; it belongs in [sim]' in msg


def test_bundled_scenes_by_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no file of that name here
    sc = scene.load("zhang2012_seam1")
    assert sc.name == "zhang2012_seam1" and sc.path.name == "zhang2012_seam1.toml"
    assert scene.load("fdv8_tee_saddle").cell == "my2019_positioner"
    with pytest.raises(InputError, match="nor a bundled scene; did you mean zhang2012_seam3"):
        scene.load("zhang2012_seam9")


def test_a_copied_scene_names_every_missing_file_at_once(tmp_path):
    """Copied out of the bundled scenes with its data renamed: one message, every file."""
    src = (REPO / "scenes" / "zhang2012_tee_saddle.toml").read_text()
    bad = src.replace("zhang2012_calibration.csv", "no_such_calibration.csv") \
        .replace("tee_main.stl", "no_such_main.stl")
    p = tmp_path / "copy.toml"
    p.write_text(bad)
    msg = _refused(p)
    assert "2 files not found" in msg
    assert "no_such_calibration.csv" in msg and "no_such_main.stl" in msg
    p.write_text(src)  # as bundled: its data is found among the bundled files
    assert scene.load(p).parts.meshes


def test_each_arm_of_the_two_robot_model_is_its_scene_robot_or_the_run_stops(monkeypatch):
    """Each arm of the cell's model is built from the robot the scene names for it (the cell
    always simulated the Table-1 arm, 2.3 m off a UR5e's FK); a model whose arm is not its
    robot stops the run naming the robot and the distance."""
    import dataclasses

    from dualweld_sim.robots.source import RobotSource
    from dualweld_sim.sim.flange_check import ModelMismatch, flange_error

    kind = cells.get("zhang2012")
    sc = scene.load("zhang2012_seam2")
    task = dataclasses.replace(sc, robot1=RobotSource(name="ur5e"),
                               robot2=RobotSource(name="zhang2012_arm_urdf"))
    model = kind.build_model(task).model
    ur5e, arm = robots.get("ur5e"), robots.get("zhang2012_arm")
    rng = np.random.default_rng(3)
    for k, (robot, T) in enumerate(((ur5e, np.eye(4)), (arm, sc.T_R1_R2))):
        q = rng.uniform(robot.limits.lower, robot.limits.upper, size=(20, 6))
        joints = [f"r{k + 1}/joint{i}" for i in range(1, 7)]
        dp, da = flange_error(model, joints, f"r{k + 1}/flange", robot.fk, T, q)
        assert dp < 1e-9 and da < 1e-6
    # a robot whose MuJoCo model is another arm's: the run stops
    monkeypatch.setitem(robots._REGISTRY, "ur5e_wrong_mjcf", lambda: robots.get("ur5e"))
    monkeypatch.setitem(robots._CELLS, "ur5e_wrong_mjcf", ("zhang2012",))
    monkeypatch.setitem(robots._MJCF, "ur5e_wrong_mjcf", lambda: robots.mjcf("zhang2012_arm"))
    with pytest.raises(ModelMismatch, match=r"r2 \(ur5e_wrong_mjcf\).* mm .*not built from"):
        kind.build_model(dataclasses.replace(sc, robot2=RobotSource(name="ur5e_wrong_mjcf")))
