"""The positioner cell's welding robot named by the scene, as in the two-robot cell: the FD-V8
(default), a registered arm, a URDF file or an OPW table, with a torch on its flange.
``scenes/my2019_fanuc_m10ia_helix.toml``: the Fanuc M-10iA of ROS-Industrial's
fanuc_m10ia_support (J3 against J2: a DH sign) on the rotary positioner, end to end."""
from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from dualweld_sim import robots, scene
from dualweld_sim.errors import InputError
from dualweld_sim.robots import fdv8

ROOT = Path(__file__).resolve().parents[1]
FANUC = ROOT / "scenes" / "my2019_fanuc_m10ia_helix.toml"


@pytest.fixture(scope="module")
def fanuc():
    return scene.load(FANUC)


def test_scene_names_the_fanuc_and_check_says_which_ik(fanuc):
    from dualweld_sim.scene_command import describe

    assert fanuc.robot == "m10ia.urdf" and fanuc.robot_source.is_file
    arm = fanuc.robot_source.load()
    assert arm.ik_solver.name == "spherical" and arm.chain.signs[2] == -1.0
    rb = describe(fanuc)["robots"][0]
    assert rb["model"] == "m10ia.urdf" and rb["tool_link"] == "tool0"
    assert "closed-loop" in rb["ik"] and "closed form, all 8 branches" in rb["ik"]
    assert rb["torch_T_flange_tip"]["xyz_mm"] == pytest.approx([0.0, 0.0, 303.0])


def test_cell_chain_is_the_arm_with_its_torch(fanuc):
    """The standard-DH chain the CLIK walks (converted from the arm's modified DH, J3's sign
    kept) is the arm's FK times the torch, batched and on the single-pose kernel; its relative
    Jacobian matches central finite differences of that FK."""
    cell = fanuc.redundant_cell()
    arm, tool = fanuc.robot_source.load(), fanuc.torch_tool
    rng = np.random.default_rng(4)
    q = rng.uniform(cell.lower, cell.upper, size=(40, 7))
    q[:, 6] = rng.uniform(-np.pi, np.pi, 40)
    T_B_W = cell.fk_work(q)
    want = np.linalg.inv(T_B_W) @ arm.fk(q[:, :6]) @ tool
    assert np.abs(cell.fk_tool_in_work(q) - want).max() < 1e-12
    batched = cell.tool_in_work(q)
    h = 1e-6
    for k in range(5):
        one = cell.tool_in_work(q[k])
        assert np.abs(one.T - want[k]).max() < 1e-12
        assert np.abs(one.J - batched.J[k]).max() < 1e-12
        fd = np.zeros((6, 7))
        for j in range(7):
            dq = np.zeros(7)
            dq[j] = h
            Tp, Tm = cell.fk_tool_in_work(q[k] + dq), cell.fk_tool_in_work(q[k] - dq)
            fd[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            dR = Tp[:3, :3] @ Tm[:3, :3].T
            fd[3:, j] = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0],
                                  dR[1, 0] - dR[0, 1]]) / (4 * h)
        assert np.abs(one.J - fd).max() < 1e-7


def test_standard_chain_of_a_modified_chain_with_signs():
    arm = robots.get("kuka_kr6_r700_sixx_opw")   # OPW signs -1 on joints 1, 4, 6
    tool = np.eye(4)
    tool[:3, 3] = [0.01, -0.02, 0.2]
    ch = fdv8.standard_chain(arm.chain, tool)
    q = np.random.default_rng(8).uniform(arm.limits.lower, arm.limits.upper, size=(50, 6))
    assert np.abs(ch.fk(q) - arm.fk(q) @ tool).max() < 1e-12
    assert list(ch.signs) == list(arm.chain.signs)


def test_fanuc_helix_runs_end_to_end_and_passes(tmp_path):
    """The bundled Fanuc scene (the paper's law off to save time): planned with the CLIK from
    the Fanuc's closed-form start seeds, simulated as the converted URDF with its collision
    meshes and the torch (flange checked against FK at the start), every check passes."""
    from dualweld_sim import pipeline

    text = FANUC.read_text().replace("compare_paper_law = true", "compare_paper_law = false")
    text = text.replace('"../models/', f'"{ROOT}/models/')
    p = tmp_path / "fanuc.toml"
    p.write_text(text)
    sc = scene.load(p)
    pipeline.run(sc, tmp_path / "out", video=False, plots=False, progress=False)
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    m = rep["metrics"]
    assert rep["passed"], rep["failed_checks"]
    assert m["max_path_error_m"] < 1e-9 and m["max_seam_deviation_mm"] < 0.5
    assert m["collisions"] == [] and m["min_clearance_mm"] >= 5.0
    assert m["positioner_turn_deg"][0] == pytest.approx(720.0, abs=1.0)   # two turns
    plan = json.loads((tmp_path / "out" / "plan.json").read_text())
    assert plan["kinematics"]["robot"]["urdf"].endswith("m10ia.urdf")
    assert (tmp_path / "out" / "program" / "rapid" / "T_ROB1.mod").is_file()


def test_an_opw_robot_on_the_positioner(tmp_path):
    """``robot_opw``: the KR 6 R700 sixx's OPW set as the welding robot; the cell's chain is
    its OPW FK with the torch."""
    from dualweld_sim.robots import opw

    p, lim = opw.OPW_EXAMPLES["kuka_kr6_r700_sixx"], opw.BUNDLED_LIMITS["kuka_kr6_r700_sixx"]
    t = {f"{k}_mm": getattr(p, k) * 1e3 for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4")}
    t.update(offsets_deg=np.rad2deg(p.offset).tolist(), signs=[int(s) for s in p.signs],
             lower_deg=np.rad2deg(lim.lower).tolist(), upper_deg=np.rad2deg(lim.upper).tolist(),
             speed_deg_s=np.rad2deg(lim.max_speed).tolist())
    table = ", ".join(f"{k} = {v!r}" for k, v in t.items())
    text = re.sub(r'robot = ".*"', f"robot_opw = {{ {table} }}", FANUC.read_text())
    path = tmp_path / "opw.toml"
    path.write_text(text)
    sc = scene.load(path)
    assert sc.robot == "robot_opw" and sc.robot_source.is_opw
    cell = sc.redundant_cell()
    q = np.random.default_rng(2).uniform(cell.lower[:6], cell.upper[:6], size=(20, 6))
    assert np.abs(cell.fk_tool(np.hstack([q, np.zeros((20, 1))]))
                  - opw.forward(p, q) @ sc.torch_tool).max() < 1e-12


@pytest.mark.parametrize("edit, pattern", [
    (('torch_xyz_mm = [0.0, 0.0, 303.0]', 'torch_tilt_deg = -45.0'),
     r"\[robots\] torch_tilt_deg is the FD-V8's torch"),
    (('robot = "../models/fanuc_m10ia_support/urdf/m10ia.urdf"', 'robot = "fdv8"'),
     r"\[robots\] torch_xyz_mm applies to an arm robot"),
    (('robot = "../models/fanuc_m10ia_support/urdf/m10ia.urdf"', 'robot = "kr1000"'),
     r"\[robots\] unknown robot \"kr1000\" \(available: fdv8, "),
    (('robot = "../models/fanuc_m10ia_support/urdf/m10ia.urdf"', 'robot = "nosuch.urdf"'),
     r"\[robots\] robot: URDF file \"nosuch.urdf\" not found"),
    (('positioner = "rotary_1axis"', 'positioner = "rotary_1axis"\nrobot_opw = { a1_mm = 1 }'),
     r"\[robots\] give either robot or robot_opw, not both"),
])
def test_bad_robot_keys_are_refused_naming_the_key(tmp_path, edit, pattern):
    text = FANUC.read_text().replace('"../models/', f'"{ROOT}/models/')
    old, new = edit
    old = old.replace('"../models/', f'"{ROOT}/models/')
    assert old in text
    p = tmp_path / "bad.toml"
    p.write_text(text.replace(old, new))
    with pytest.raises(InputError) as exc:
        scene.load(p)
    msg = str(exc.value)
    assert re.match(r"bad\.toml:\d+: ", msg) and "\n" not in msg, msg
    assert re.search(pattern, msg), msg
