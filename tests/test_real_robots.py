"""Real robots from public ROS-Industrial support packages (models/*_support, tests/data/robots;
each folder's SOURCE.md names the repository, commit and licence): their URDFs load, their FK is
yourdfpy's, they convert to MuJoCo with the flange on FK, and scenes name them by file.

Bad descriptions (NaN, duplicate names, malformed XML, unexpanded xacro) are refused with one
line naming the file, line and element.
"""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from dualweld_sim.errors import InputError
from dualweld_sim.robots.description import check_urdf, prepare_urdf, resolve_uri
from dualweld_sim.robots.source import RobotSource
from dualweld_sim.sim.flange_check import flange_error

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "robots"
REAL = {
    "kuka_kr16_2": ROOT / "models/kuka_kr16_support/urdf/kr16_2.urdf",
    "abb_irb2400": ROOT / "models/abb_irb2400_support/urdf/irb2400.urdf",
    "fanuc_m10ia": ROOT / "models/fanuc_m10ia_support/urdf/m10ia.urdf",
    "ur5e": DATA / "ur_description/urdf/ur5e.urdf",
}
JOINTS = [f"joint{i}" for i in range(1, 7)]


@pytest.fixture(scope="module")
def converted():
    """Each real robot: (its kinematic model, its compiled single-arm MuJoCo model)."""
    out = {}
    for name, f in REAL.items():
        src = RobotSource(urdf=f)
        out[name] = (src.load(), src.mjcf().compile())
    return out


def _configs(robot, n: int = 30, seed: int = 5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = robot.limits.lower, robot.limits.upper
    return np.vstack([np.clip(np.zeros(6), lo, hi), rng.uniform(lo, hi, size=(n, 6))])


@pytest.mark.parametrize("name", sorted(REAL))
def test_fk_is_yourdfpys(name, converted):
    """The robot's FK (closed-form DH for the KUKA and ABB, the URDF chain for the others)
    equals yourdfpy's own transform tool0 <- base_link at random in-range configurations."""
    import yourdfpy

    robot, _ = converted[name]
    prep = prepare_urdf(REAL[name], meshes=False)
    u = yourdfpy.URDF.load(str(prep.path), build_scene_graph=True, load_meshes=False)
    info = robot.urdf
    worst = 0.0
    for q in _configs(robot):
        u.update_cfg(dict(zip(info.joint_names, q)))
        T = u.get_transform(info.tool_link, info.base_link)
        worst = max(worst, float(np.abs(T - robot.fk(q)).max()))
    assert worst < 1e-9, f"{name}: FK differs from yourdfpy by {worst:.3g}"


@pytest.mark.parametrize("name", sorted(REAL))
def test_mjcf_flange_is_fk(name, converted):
    """The converted model's flange site sits at the robot's FK within 1e-9 m."""
    robot, model = converted[name]
    dp, da = flange_error(model, JOINTS, "flange", robot.fk, np.eye(4), _configs(robot))
    assert dp < 1e-9 and da < 1e-6, (name, dp, da)


def test_which_ik_each_real_robot_gets(converted):
    """Every real arm here gets a closed form, saying which: KUKA, ABB and the Fanuc (joint 3
    against joint 2, a DH sign) the spherical-wrist solver, the UR5e the offset-wrist one."""
    solvers = {n: (r.ik_method, r.ik_solver.name) for n, (r, _) in converted.items()}
    assert solvers == {"kuka_kr16_2": ("closed_form", "spherical"),
                       "abb_irb2400": ("closed_form", "spherical"),
                       "fanuc_m10ia": ("closed_form", "spherical"),
                       "ur5e": ("closed_form", "offset_wrist")}
    d = RobotSource(urdf=REAL["fanuc_m10ia"]).describe()
    assert d["ik"].startswith("closed form, all 8 branches") and "spherical wrist" in d["ik"]
    assert "offset wrist" in RobotSource(urdf=REAL["ur5e"]).describe()["ik"]
    assert d["base_link"] == "base_link" and d["tool_link"] == "tool0"


def test_ros_base_link_dae_visuals_and_collision_meshes(converted):
    """The ROS ``base`` frame link no longer blocks the renaming (renamed urdf_base); the
    KR 16's COLLADA visuals are converted (mesh geoms in group 2) and its STL collision meshes
    are collision geoms (group 3, colliding)."""
    import mujoco

    _, model = converted["kuka_kr16_2"]
    names = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(model.nbody)}
    assert {"base", "link1", "link6"} <= names
    _, abb = converted["abb_irb2400"]
    abb_names = {mujoco.mj_id2name(abb, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(abb.nbody)}
    assert "urdf_base" in abb_names and "base" in abb_names
    mesh = model.geom_type == mujoco.mjtGeom.mjGEOM_MESH
    visual = mesh & (model.geom_group == 2)
    collision = mesh & (model.geom_group == 3) & (model.geom_contype == 1)
    assert visual.sum() == 7 and collision.sum() == 7   # base_link, link_1..link_6
    for g in np.flatnonzero(visual):
        assert model.mesh_vertnum[model.geom_dataid[g]] > 100


def test_mesh_uris_package_file_and_relative(tmp_path):
    """package:// through the package.xml found walking up (or package_path), file://, and
    paths relative to the URDF's folder."""
    urdf_dir = ROOT / "models/kuka_kr16_support/urdf"
    pkg = ROOT / "models/kuka_kr16_support"
    rel = "meshes/kr16_2/collision/link_1.stl"
    assert resolve_uri(f"package://kuka_kr16_support/{rel}", urdf_dir) == pkg / rel
    assert resolve_uri(f"file://{pkg / rel}", urdf_dir) == pkg / rel
    assert resolve_uri(f"../{rel}", urdf_dir) == urdf_dir / ".." / rel
    assert resolve_uri("package://no_such_pkg/x.stl", urdf_dir) is None
    # the URDF copied away from its package: refused naming the package, found with
    # package_path
    lone = tmp_path / "kr16_2.urdf"
    shutil.copy(REAL["kuka_kr16_2"], lone)
    with pytest.raises(InputError, match=r"kr16_2\.urdf:\d+: link 'base_link' <visual> "
                                         r"<geometry> mesh .*package 'kuka_kr16_support' not "
                                         r"found.*package_path"):
        prepare_urdf(lone)
    src = RobotSource(urdf=lone, package_path=pkg)
    model = src.mjcf().compile()
    robot = src.load()
    dp, _ = flange_error(model, JOINTS, "flange", robot.fk, np.eye(4), _configs(robot, 5))
    assert dp < 1e-9


def _with_passive_lever(tmp_path: Path) -> Path:
    """The KR 16 with a balancer lever off the chain: a passive revolute joint and a mimic joint
    below it, as large ABB and Fanuc arms have."""
    text = REAL["kuka_kr16_2"].read_text()
    lever = """
  <link name="balancer"/>
  <link name="balancer_rod"/>
  <joint name="balancer_joint" type="revolute">
    <parent link="link_1"/><child link="balancer"/>
    <origin xyz="0.1 0 0.3" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="0" velocity="1"/>
  </joint>
  <joint name="balancer_rod_joint" type="revolute">
    <parent link="balancer"/><child link="balancer_rod"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="0" velocity="1"/>
    <mimic joint="joint_a2" multiplier="-1" offset="0"/>
  </joint>
</robot>"""
    f = tmp_path / "urdf" / "kr16_lever.urdf"
    f.parent.mkdir()
    f.write_text(text.replace("</robot>", lever))
    return f


def test_passive_and_mimic_joints_off_the_chain_are_held_fixed(tmp_path, converted):
    """A passive and a mimic joint off the base-to-tool chain are held fixed (and named); the
    chain's FK is unchanged and the arm converts."""
    f = _with_passive_lever(tmp_path)
    src = RobotSource(urdf=f, package_path=ROOT / "models/kuka_kr16_support")
    assert src.prepared().held_fixed == ("balancer_joint", "balancer_rod_joint")
    assert src.describe()["held_fixed"] == ["balancer_joint", "balancer_rod_joint"]
    robot = src.load()
    ref, _ = converted["kuka_kr16_2"]
    q = _configs(ref, 10)
    assert np.abs(robot.fk(q) - ref.fk(q)).max() < 1e-12
    model = src.mjcf().compile()
    assert model.njnt == 6
    dp, _ = flange_error(model, JOINTS, "flange", robot.fk, np.eye(4), q)
    assert dp < 1e-9


BAD = [
    ("nan_origin", lambda t: t.replace('xyz="0 0 0.675"', 'xyz="0 nan 0.675"', 1),
     r"bad\.urdf:(\d+): joint 'joint_a1' <origin xyz=\"0 nan 0\.675\"> has a NaN or infinite"),
    ("inf_limit", lambda t: t.replace('velocity="2.72271363311"', 'velocity="inf"', 1),
     r"bad\.urdf:(\d+): joint '\w+' <limit velocity=\"inf\"> has a NaN or infinite value"),
    ("duplicate_joint", lambda t: t.replace('<joint name="joint_a2"', '<joint name="joint_a1"'),
     r"bad\.urdf:(\d+): duplicate joint name 'joint_a1' \(first at line \d+\)"),
    ("duplicate_link", lambda t: t.replace('<link name="link_6">', '<link name="link_5">'),
     r"bad\.urdf:(\d+): duplicate link name 'link_5' \(first at line \d+\)"),
    ("malformed_xml", lambda t: t.replace("</joint>", "</joint", 1),
     r"bad\.urdf:(\d+): malformed XML: "),
    ("xacro_element", lambda t: t.replace(   # (the KR 16's file declares the xacro namespace)
        "</robot>", '<xacro:include filename="x.xacro"/></robot>'),
     r"bad\.urdf:(\d+): <include> is an unexpanded xacro element; expand the file first"),
    ("xacro_substitution", lambda t: t.replace('velocity="2.72271363311"', 'velocity="${v}"', 1),
     r"bad\.urdf:(\d+): joint '\w+' <limit velocity=\"\$\{v\}\"> is an unexpanded xacro "
     r"substitution"),
]


@pytest.mark.parametrize("case,edit,pattern", BAD, ids=[b[0] for b in BAD])
def test_bad_descriptions_name_file_line_and_element(tmp_path, case, edit, pattern):
    text = REAL["kuka_kr16_2"].read_text()
    bad = edit(text)
    assert bad != text
    f = tmp_path / "bad.urdf"
    f.write_text(bad)
    with pytest.raises(InputError) as exc:
        check_urdf(f)
    msg = str(exc.value)
    m = re.search(pattern, msg)
    assert m and "\n" not in msg, msg
    # the line named is the line of the offending element (or of the XML error)
    line = int(m.group(1))
    assert 1 <= line <= len(bad.splitlines())
    if case in ("nan_origin", "inf_limit", "xacro_substitution"):
        assert any(tok in bad.splitlines()[line - 1] for tok in ("nan", "inf", "${v}"))


def _scene_with(tmp_path: Path, r1: str, r2: str, extra: str = "") -> Path:
    text = (ROOT / "scenes/zhang2012_kr16_irb2400.toml").read_text()
    text = re.sub(r'r1_model = ".*"', f'r1_model = "{r1}"', text)
    text = re.sub(r'r2_model = ".*"', f'r2_model = "{r2}"' + extra, text)
    p = tmp_path / "scene.toml"
    p.write_text(text)
    return p


def test_scene_names_each_robot_by_file_or_name(tmp_path):
    """r1 a URDF file relative to the scene, r2 a registered name: scene check says which
    model or file each robot is and which IK it gets."""
    from dualweld_sim import scene
    from dualweld_sim.scene_command import describe

    shutil.copytree(ROOT / "models/fanuc_m10ia_support", tmp_path / "fanuc_m10ia_support")
    p = _scene_with(tmp_path, "fanuc_m10ia_support/urdf/m10ia.urdf", "zhang2012_arm_urdf")
    sc = scene.load(p)
    assert sc.robot1.urdf == (tmp_path / "fanuc_m10ia_support/urdf/m10ia.urdf").resolve()
    assert sc.robot2.name == "zhang2012_arm_urdf"
    rb = describe(sc)["robots"]
    assert rb[0]["model"] == "m10ia.urdf" and rb[0]["ik"].startswith("closed form, all 8")
    assert rb[1]["model"] == "zhang2012_arm_urdf" and rb[1]["ik"].startswith("closed form")


def test_scene_with_a_bad_robot_file_exits_2_with_one_line(tmp_path, capsys):
    """A scene naming a URDF with a NaN: exit 2, one line naming the scene key, the URDF file,
    line and element; a missing URDF file: exit 2 naming it."""
    from dualweld_sim.cli import main

    bad = tmp_path / "bad.urdf"
    bad.write_text(REAL["kuka_kr16_2"].read_text().replace('xyz="0 0 0.675"', 'xyz="0 nan 0.675"'))
    p = _scene_with(tmp_path, "bad.urdf", "zhang2012_arm")
    capsys.readouterr()
    assert main(["scene", "check", str(p)]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1, err
    assert re.search(r"scene\.toml:\d+: \[robots\] r1_model = \"bad\.urdf\": .*bad\.urdf:\d+: "
                     r"joint 'joint_a1' <origin xyz=\"0 nan 0\.675\"> has a NaN", err[0]), err[0]
    p = _scene_with(tmp_path, "no_such.urdf", "zhang2012_arm")
    assert main(["scene", "check", str(p)]) == 2
    assert 'URDF file "no_such.urdf" not found' in capsys.readouterr().err


def test_bundled_real_robot_scene_runs_end_to_end(tmp_path):
    """scenes/zhang2012_kr16_irb2400.toml: the KUKA KR 16-2 welds seam 2 of a bent pipe that
    the ABB IRB 2400 turns under it, each planned with its own closed-form IK and simulated as
    its own converted model (flange checked at the start); the report says PASSED with the
    numbers the checks measured."""
    import json

    from dualweld_sim import pipeline, scene

    sc = scene.load(ROOT / "scenes/zhang2012_kr16_irb2400.toml")
    assert [s.load().ik_method for s in (sc.robot1, sc.robot2)] == ["closed_form"] * 2
    pipeline.run(sc, tmp_path, video=False, plots=False, progress=False)
    rep = json.loads((tmp_path / "report.json").read_text())
    m = rep["metrics"]
    assert rep["passed"], rep["failed_checks"]
    assert m["max_seam_deviation_mm"] < 0.5 and m["max_downhand_deviation_deg"] < 0.1
    assert m["min_clearance_mm"] >= 5.0 and m["collisions"] == []
    assert m["weld_time_s"] == pytest.approx(26.0, abs=0.05)   # two 191.8 mm arcs at 16 mm/s


def test_converted_arm_servos_are_sized_with_their_payload():
    """In the cell, each converted arm's servo gains are sized on the joint inertia it moves
    there (tool and part included): kp = M_ii (2 pi 10 Hz)^2 at home, kv = 2 M_ii (2 pi 10 Hz),
    to 3 significant digits; the bare arm's are smaller (no payload)."""
    import mujoco

    from dualweld_sim import cells, scene

    sc = scene.load(ROOT / "scenes/zhang2012_kr16_irb2400.toml")
    model = cells.get("zhang2012").build_model(sc).model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    w = 2 * np.pi * 10.0
    bare = sc.robot2.mjcf().compile()
    for robot in ("r1", "r2"):
        for i in range(1, 7):
            a = model.actuator(f"{robot}/act{i}").id
            dof = model.jnt_dofadr[model.joint(f"{robot}/joint{i}").id]
            assert model.actuator_gainprm[a, 0] == pytest.approx(M[dof, dof] * w * w, rel=5e-3)
            assert -model.actuator_biasprm[a, 2] == pytest.approx(2 * M[dof, dof] * w, rel=5e-3)
    r2_act6 = model.actuator("r2/act6").id
    assert model.actuator_gainprm[r2_act6, 0] > 10 * bare.actuator("act6").gainprm[0]
