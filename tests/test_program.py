"""Robot programs (issue 14): target reduction against the controller's interpolation, the
configuration data, golden files, the readers' refusals, and round trips (plan, export, read
back, re-simulate) on seam 2 and the helix."""
from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from dualweld_sim import robots
from dualweld_sim import transforms as tf
from dualweld_sim.errors import InputError
from dualweld_sim.program import cells, conf, registry
from dualweld_sim.program.controller import _Path
from dualweld_sim.program.export import render, write_programs
from dualweld_sim.program.readback import ProgramError
from dualweld_sim.program.reduce import PathSamples, reduce_path
from dualweld_sim.program.runinfo import RunData, RunSegment
from dualweld_sim.scenefile.envelope import EXPORT_DIALECTS

GOLDEN = Path(__file__).parent / "golden" / "program"
UPDATE = os.environ.get("DUALWELD_UPDATE_GOLDEN") == "1"


def test_dialect_names_agree_with_the_scene_reader():
    assert registry.names() == sorted(EXPORT_DIALECTS)
    for name in registry.names():
        assert registry.get(name).name == name


def test_the_eight_branches_have_eight_cfx_and_round_trip():
    arm = robots.get("zhang2012_arm")
    rng = np.random.default_rng(3)
    q0 = rng.uniform(arm.limits.lower, arm.limits.upper) * 0.5
    q, reach = arm.ik_branches(arm.fk(q0))
    assert reach.all()
    bits = conf.branch_bits(arm.chain, q)
    cfx = 4 * bits[:, 0] + 2 * bits[:, 1] + bits[:, 2]
    assert sorted(cfx.tolist()) == list(range(8))
    for k in range(8):
        c = conf.abb_confdata(arm.chain, q[k])
        assert conf.bits_of_cfx(c[3]) == tuple(bits[k])
        s, _ = conf.kuka_status_turn(arm.chain, q[k])
        assert conf.bits_of_status(s) == tuple(bits[k])
        kin = cells.TwoRobotKinematics(arm, arm, np.eye(4), np.eye(4), np.eye(4))
        sol, ok = kin.ik_on_branch(arm, arm.fk(q[k])[None], tuple(bits[k]), q[k])
        assert ok[0] and np.allclose(sol[0], q[k], atol=1e-9)
    # the quadrant numbers of ABB: 0 for 0..90 deg, -1 for -90..0 deg
    assert conf.quadrant(np.deg2rad([45.0, -45.0, 135.0, -181.0])).tolist() == [0, -1, 1, -3]


def _controller_error(path: PathSamples, pieces) -> tuple[float, float]:
    """Largest position / angle error of the planned samples from the controller's own
    interpolation (program.controller._Path, an implementation apart from the reducer's), each
    sample against the interpolated pose at its projection onto the line or circle."""
    worst_p, worst_a = 0.0, 0.0
    for pc in pieces:
        p = _Path(path.T[pc.a], path.T[pc.b], None if pc.via is None else path.T[pc.via])
        x = path.T[pc.a + 1:pc.b, :3, 3]
        if p.circ is None:
            d = path.T[pc.b, :3, 3] - path.T[pc.a, :3, 3]
            lam = np.clip((x - path.T[pc.a, :3, 3]) @ d / (d @ d), 0, 1)
        else:
            c, n, r, e1, e2, ang = p.circ
            lam = np.mod(np.arctan2((x - c) @ e2, (x - c) @ e1), 2 * np.pi) / ang
        T = p.at(lam)
        worst_p = max(worst_p, float(np.max(np.linalg.norm(T[:, :3, 3] - x, axis=1),
                                            initial=0.0)))
        ang_err = tf.rotation_angle(np.swapaxes(T[:, :3, :3], -1, -2)
                                    @ path.T[pc.a + 1:pc.b, :3, :3])
        worst_a = max(worst_a, float(np.max(ang_err, initial=0.0)))
    return worst_p, worst_a


def _poses(p: np.ndarray, R: np.ndarray) -> np.ndarray:
    T = np.tile(np.eye(4), (len(p), 1, 1))
    T[:, :3, :3], T[:, :3, 3] = R, p
    return T


def test_a_circle_is_one_circular_move_a_line_one_linear_move():
    phi = np.linspace(0.0, 1.5, 301)
    p = 0.1 * np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=1)
    R = np.stack([tf.rot("z", f) @ tf.rot("x", 0.3) for f in phi])
    circ = reduce_path(PathSamples(_poses(p, R), None, np.zeros((301, 0))), 5e-5, 1.7e-3)
    assert len(circ) == 1 and circ[0].via is not None
    line = reduce_path(PathSamples(_poses(np.outer(phi, [0.1, 0.0, 0.02]), R[:1].repeat(301, 0)),
                                   None, np.zeros((301, 0))), 5e-5, 1.7e-3)
    assert len(line) == 1 and line[0].via is None


def test_reduced_moves_keep_the_tolerance_on_a_wavy_path():
    s = np.linspace(0.0, 0.3, 1501)
    p = np.stack([s, 0.01 * np.sin(40 * s), 0.004 * np.cos(25 * s)], axis=1)
    R = np.stack([tf.rot("z", 0.4 * np.sin(20 * x)) @ tf.rot("y", 2 * x) for x in s])
    path = PathSamples(_poses(p, R), None, np.zeros((len(s), 0)))
    pieces = reduce_path(path, 5e-5, np.deg2rad(0.1))
    assert pieces[0].a == 0 and pieces[-1].b == len(s) - 1
    assert all(a.b == b.a for a, b in zip(pieces, pieces[1:]))
    worst_p, worst_a = _controller_error(path, pieces)
    assert worst_p <= 5e-5 * (1 + 1e-9) and worst_a <= np.deg2rad(0.1) * (1 + 1e-9)
    assert len(pieces) < len(s) / 10


# -- small synthetic runs: golden files and the readers --------------------------------------

def _zhang_run() -> RunData:
    """r1 holds still, r2 turns its joint 6 by 40 deg while welding (the torch tip runs on a
    circle in the work object), joint moves before and after."""
    arm = robots.get("zhang2012_arm")
    q1 = np.deg2rad([10.0, -20.0, 30.0, 5.0, 40.0, 15.0])
    q2a = np.deg2rad([170.0, -60.0, 120.0, 40.0, 30.0, -50.0])
    n_move, n_weld = 21, 81
    s = np.linspace(0, 1, n_move)[:, None]
    home = np.concatenate([q1, q2a]) - np.deg2rad([5, 5, 5, 5, 5, 5, 5, 5, 5, 5, 5, 5])
    move = home + s * (np.concatenate([q1, q2a]) - home)
    weld = np.tile(np.concatenate([q1, q2a]), (n_weld, 1))
    weld[:, 11] += np.linspace(0.0, np.deg2rad(40.0), n_weld)
    back = weld[-1] + s * (home - weld[-1])
    q = np.concatenate([move, weld[1:], back[1:]])
    segs = (RunSegment("move_to_start", 0, 20, False), RunSegment("weld_arc1", 20, 100, True),
            RunSegment("return_home", 100, 120, False))
    T_R1_R2 = tf.make(tf.rot("z", np.pi), np.array([2.0, 0.3, 0.0]))
    torch = tf.make(tf.rot("y", -np.pi / 4), np.array([0.0, 0.0, 0.303]))
    grip = tf.make(tf.rot("x", np.pi / 2), np.array([0.1, 0.0, 0.41]))
    kin = cells.TwoRobotKinematics(arm, arm, T_R1_R2, torch, grip)
    Tw = kin.torch_in_wobj(weld)
    info = _info("zhang2012", {"robot1": {"name": "zhang2012_arm"},
                               "robot2": {"name": "zhang2012_arm"}, "T_R1_R2": T_R1_R2.tolist(),
                               "torch_tool": torch.tolist(), "carrier_tool": grip.tolist()},
                 ["rapid"], q)
    return RunData(np.arange(len(q)) * 0.01, q, segs, Tw[:, :3, 3], Tw[:, :3, 2], Tw[:, :3, 0],
                   info)


def _positioner_run() -> RunData:
    """The FD-V8 holds still, the positioner turns 30 deg while welding."""
    from dualweld_sim.robots import fdv8

    cell = fdv8.make_cell(-np.pi / 4, "rotary_1axis")
    qw = np.deg2rad([5.0, 20.0, -10.0, 10.0, 60.0, 20.0, 0.0])
    home = qw - np.deg2rad([5, 5, 5, 5, 5, 5, 0])
    s = np.linspace(0, 1, 21)[:, None]
    weld = np.tile(qw, (61, 1))
    weld[:, 6] += np.linspace(0.0, np.deg2rad(30.0), 61)
    back = weld[-1] + s * (np.concatenate([home[:6], weld[-1, 6:]]) - weld[-1])
    q = np.concatenate([home + s * (qw - home), weld[1:], back[1:]])
    segs = (RunSegment("move_to_start", 0, 20, False), RunSegment("weld", 20, 80, True),
            RunSegment("return_home", 80, 100, False))
    Tw = np.linalg.inv(cell.fk_work(weld)) @ cell.fk_tool(weld)
    info = _info("my2019_positioner", {"torch_tilt": -np.pi / 4, "positioner": "rotary_1axis"},
                 ["rapid", "krl"], q)
    return RunData(np.arange(len(q)) * 0.01, q, segs, Tw[:, :3, 3], Tw[:, :3, 2], Tw[:, :3, 0],
                   info)


def _info(cell: str, kin: dict, dialects: list[str], q: np.ndarray) -> dict:
    n = q.shape[1]
    return {"format": 1, "scene": f"golden_{cell}", "cell": cell, "dt_s": 0.01,
            "joints": {"names": [f"j{k}" for k in range(n)], "lower": [-7.0] * n,
                       "upper": [7.0] * n, "max_speed": [1.0] * n, "max_accel": [3.0] * n},
            "segments": [], "T_S_T1": np.eye(4).tolist(), "transition_speed_fraction": 0.5,
            "approach_speed_m_s": 0.05, "limits": {}, "kinematics": kin,
            "weld_speed_m_s": 0.01, "ramp_s": 0.5,
            "export": {"dialects": dialects, "tolerance_m": 5e-5,
                       "tolerance_rad": float(np.deg2rad(0.1))}}


CASES = {"two_robot": _zhang_run, "positioner": _positioner_run}


@pytest.mark.parametrize("case", sorted(CASES))
def test_golden_files(case, tmp_path):
    run = CASES[case]()
    desc, texts = render(run)
    for dialect, files in texts.items():
        for fname, text in files.items():
            g = GOLDEN / case / dialect / fname
            if UPDATE:
                g.parent.mkdir(parents=True, exist_ok=True)
                g.write_text(text, encoding="utf-8")
            assert g.read_text(encoding="utf-8") == text, f"{g} differs"
    # the weld is a turn about one axis: one circular move (and the seam start)
    assert desc.weld_targets == 3
    assert [m.kind for m in desc.moves] == ["joint", "linear", "circular", "joint"]


@pytest.mark.parametrize("case", sorted(CASES))
def test_readers_give_back_the_targets(case, tmp_path):
    run = CASES[case]()
    desc, texts = render(run)
    write_programs(run, lambda n: tmp_path / n)
    kin = desc.kin
    for dialect in texts:
        prog = registry.get(dialect).read(tmp_path / registry.get(dialect).folder)
        moves = prog.tasks[0].moves
        assert len(moves) == len(desc.moves) + 1          # + the start
        assert np.allclose(moves[0].to.joints, run.q[0, :6], atol=1e-8)   # 1e-6 deg written
        weld = [m for m in moves if m.weld]
        assert len(weld) == 1 and weld[0].kind == "circular"
        T_end = kin.torch_in_wobj(run.q[80 if case == "positioner" else 100][None])[0]
        assert np.allclose(weld[0].to.pose[:3, 3], T_end[:3, 3], atol=1e-7)   # 0.1 um written
        assert tf.rotation_angle(weld[0].to.pose[:3, :3].T @ T_end[:3, :3]) < 5e-8  # 1e-6 deg
        bits = conf.branch_bits(kin.chain, run.q[20, :6])
        assert weld[0].to.bits == tuple(bits)
        assert weld[0].speed == pytest.approx(0.01)
        if case == "two_robot":
            ids1 = [m.ident for m in prog.tasks[0].moves]
            ids2 = [m.ident for m in prog.tasks[1].moves]
            assert ids1 == ids2 and len(set(ids1)) == len(ids1)


def _copy_golden(case: str, dialect: str, tmp_path: Path) -> Path:
    dst = tmp_path / dialect
    shutil.copytree(GOLDEN / case / dialect, dst)
    return dst


def _edit(path: Path, old: str, new: str, count: int = 1) -> int:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, count))
    return text[:text.index(old)].count("\n") + 1


@pytest.mark.parametrize("edit, message", [
    ((" \\ID:=30", ""), "has no \\ID"),
    (("undef", None), "undeclared data name"),
    (("unknown", None), "unknown instruction"),
])
def test_malformed_rapid_is_refused_with_file_and_line(edit, message, tmp_path):
    d = _copy_golden("two_robot", "rapid", tmp_path)
    f = d / "T_ROB1.mod"
    text = f.read_text()
    if edit[0] == "undef":
        line = _edit(f, "vWeld, seam1, weld1", "vWeld, seam9, weld1")
    elif edit[0] == "unknown":
        line = _edit(f, "    ConfJ \\On;", "    SetDO doArc, 1;")
    else:
        line = _edit(f, *edit)
    with pytest.raises(ProgramError, match=rf"^T_ROB1\.mod:{line}: .*{re.escape(message)}"):
        registry.get("rapid").read(d)
    del text


def test_unequal_id_lists_are_refused(tmp_path):
    d = _copy_golden("two_robot", "rapid", tmp_path)
    f = d / "T_ROB2.mod"
    lines = f.read_text().splitlines()
    k = next(i for i, s in enumerate(lines) if "\\ID:=30" in s)
    f.write_text("\n".join(lines[:k] + lines[k + 1:]) + "\n")
    with pytest.raises(ProgramError, match=r"unequal \\ID lists: T_ROB1.mod has \d+ "
                                           r"synchronized moves, T_ROB2.mod \d+"):
        registry.get("rapid").read(d)


def test_malformed_krl_is_refused_with_file_and_line(tmp_path):
    d = _copy_golden("positioner", "krl", tmp_path)
    src = d / "DUALWELD.src"
    line = _edit(src, "$CIRC_TYPE=#PATH", "SPLINE XP2")
    with pytest.raises(ProgramError, match=rf"^DUALWELD\.src:{line}: unknown instruction"):
        registry.get("krl").read(d)
    d2 = _copy_golden("positioner", "krl", tmp_path / "b")
    line = _edit(d2 / "DUALWELD.src", "CIRC XP", "CIRC YP")
    with pytest.raises(ProgramError, match=rf"^DUALWELD\.src:{line}: undeclared data name"):
        registry.get("krl").read(d2)


def test_rapidchecker_accepts_the_modules(tmp_path):
    """rapidchecker (AGPL) is only ever run as a command: DUALWELD_RAPIDCHECKER or
    `rapidchecker` on PATH; skipped without it."""
    cmd = os.environ.get("DUALWELD_RAPIDCHECKER") or shutil.which("rapidchecker")
    if not cmd:
        pytest.skip("rapidchecker is not installed (set DUALWELD_RAPIDCHECKER to its command)")
    for case in sorted(CASES):
        files = sorted((GOLDEN / case / "rapid").glob("*.mod"))
        r = subprocess.run(shlex.split(cmd) + [str(f) for f in files], capture_output=True,
                           text=True, timeout=120, cwd=tmp_path)
        assert r.returncode == 0, r.stdout + r.stderr
    bad = tmp_path / "T_ROB1.mod"
    bad.write_text((GOLDEN / "two_robot" / "rapid" / "T_ROB1.mod").read_text()
                   .replace("SyncMoveOn sync_on, task_list;", "SyncMoveOn sync_on task_list;"))
    r = subprocess.run(shlex.split(cmd) + [str(bad)], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path)
    assert r.returncode != 0


def test_kinematics_of_an_unknown_cell_is_refused():
    with pytest.raises(InputError, match="no robot program for cell kind"):
        cells.kinematics("three_robots", {})


# -- round trips: plan, export, read back, re-simulate ---------------------------------------

def _planned_run(name: str, out: Path) -> Path:
    """What ``dualweld run`` writes for a program (trajectory.csv, seam.csv, model.xml,
    plan.json, program/), from the plan alone (the run's simulation is not needed)."""
    from dualweld_sim import cells as cell_kinds, scene
    from dualweld_sim.program.runinfo import load_run, plan_info, write_plan_json
    from dualweld_sim.report.tables import write_joint_table, write_seam_table

    sc = scene.load(name)
    kind = cell_kinds.get(sc.cell)
    cm = kind.build_model(sc)
    plan = kind.plan(sc, cm.model, lambda m: None)
    joints = kind.joints(sc)
    out.mkdir(parents=True)
    write_joint_table(out / "trajectory.csv", plan.t, plan.q, joints.names)
    write_seam_table(out / "seam.csv", plan.seam_time, plan.seam_p, plan.seam_n, plan.seam_t)
    (out / "model.xml").write_text(cm.spec.to_xml(), encoding="utf-8")
    write_plan_json(out / "plan.json", plan_info(sc, sc.cell, plan, joints))
    write_programs(load_run(out), lambda n: out / "program" / n)
    return out


@pytest.fixture(scope="module")
def seam2_run(tmp_path_factory):
    return _planned_run("zhang2012_seam2", tmp_path_factory.mktemp("p") / "seam2")


@pytest.fixture(scope="module")
def helix_run(tmp_path_factory):
    return _planned_run("my2019_fdv8_helix", tmp_path_factory.mktemp("p") / "helix")


def _assert_targets_met(r) -> None:
    m = r.metrics
    assert r.passed, [c for c in r.checks if not c.passed]
    assert m["max_seam_deviation_mm"] <= 0.05
    assert m["max_planned_seam_deviation_mm"] <= 0.05
    assert m["max_downhand_deviation_deg"] <= 0.1
    assert m["max_torch_angle_deviation_deg"] <= 0.1
    assert m["collisions"] == []
    assert 10 * m["weld_targets"] <= m["planned_weld_samples"]


def test_seam2_round_trip(seam2_run):
    from dualweld_sim.program.check import check_program
    from dualweld_sim.program.runinfo import load_run

    (r,) = check_program(seam2_run / "program")
    assert r.dialect == "rapid"
    _assert_targets_met(r)
    # the export of the finished run writes the same files
    _, texts = render(load_run(seam2_run))
    for fname, text in texts["rapid"].items():
        assert (seam2_run / "program" / "rapid" / fname).read_text() == text
    # every \ID once in each task, in the same order
    ids = [re.findall(r"\\ID:=(\d+)", (seam2_run / "program" / "rapid" / f).read_text())
           for f in ("T_ROB1.mod", "T_ROB2.mod")]
    assert ids[0] == ids[1] and len(set(ids[0])) == len(ids[0]) > 10


def _flip_first_weld_conf(path: Path, pattern: str, flip, src: Path | None = None) -> None:
    """Give the target of the first weld move (found in ``src``, default ``path``) another
    branch."""
    text = path.read_text()
    target = re.search(pattern, (src or path).read_text()).group(1)
    decl = re.search(rf"^.*\b{target}\b\s*:?=.*$", text, re.M).group(0)
    path.write_text(text.replace(decl, flip(decl)))


def test_seam2_confdata_of_another_branch_fails(seam2_run, tmp_path):
    from dualweld_sim.program.check import check_program

    prog = tmp_path / "program"
    shutil.copytree(seam2_run / "program", prog)

    def flip(decl: str) -> str:   # cfx: the wrist flipped (axis 5 of the other sign)
        m = re.search(r"\],\[(-?\d+),(-?\d+),(-?\d+),(\d)\],\[", decl)
        cfx = int(m.group(4)) ^ 1
        return decl.replace(m.group(0), f"],[{m.group(1)},{m.group(2)},{m.group(3)},{cfx}],[")

    _flip_first_weld_conf(prog / "rapid" / "T_ROB1.mod", r"ArcL (p\d+) ", flip)
    (r,) = check_program(prog, seam2_run)
    assert not r.passed
    failed = {c.name for c in r.checks if not c.passed}
    assert "joint_speed" in failed or "program_configuration" in failed


def test_helix_round_trip_rapid_and_krl(helix_run):
    from dualweld_sim.program.check import check_program

    results = check_program(helix_run / "program")
    assert sorted(r.dialect for r in results) == ["krl", "rapid"]
    for r in results:
        _assert_targets_met(r)


def test_helix_status_of_another_branch_fails(helix_run, tmp_path):
    from dualweld_sim.program.check import check_program

    prog = tmp_path / "program"
    shutil.copytree(helix_run / "program" / "krl", prog / "krl")

    def flip(decl: str) -> str:   # S: the wrist flipped
        m = re.search(r",S (\d+),", decl)
        return decl.replace(m.group(0), f",S {int(m.group(1)) ^ 4},")

    _flip_first_weld_conf(prog / "krl" / "DUALWELD.dat", r"CIRC XP\d+,(XP\d+)", flip,
                          prog / "krl" / "DUALWELD.src")
    (r,) = check_program(prog, helix_run)
    assert not r.passed
    assert "program_configuration" in {c.name for c in r.checks if not c.passed}


def test_the_cli_refuses_a_malformed_program_with_exit_2(tmp_path, capsys):
    from dualweld_sim.cli import main

    d = _copy_golden("two_robot", "rapid", tmp_path / "program")
    line = _edit(d / "T_ROB2.mod", " \\ID:=40", "")
    assert main(["program", "check", str(tmp_path / "program")]) == 2
    err = capsys.readouterr().err
    assert f"T_ROB2.mod:{line}:" in err and "has no \\ID" in err


def test_the_export_table_is_read_and_checked(tmp_path):
    from dualweld_sim import resources, scene

    text = (resources.scenes_dir() / "zhang2012_seam2.toml").read_text()
    good = tmp_path / "good.toml"
    good.write_text(text + '\n[export]\ndialects = ["rapid"]\ntolerance_mm = 0.02\n'
                    'tolerance_deg = 0.05\n')
    ex = scene.load(str(good)).export
    assert ex.dialects == ("rapid",)
    assert ex.tolerance == pytest.approx(2e-5) and ex.tolerance_angle == pytest.approx(
        np.deg2rad(0.05))
    bad = tmp_path / "bad.toml"
    bad.write_text(text + '\n[export]\ndialects = ["rapd"]\n')
    with pytest.raises(InputError, match=r"bad\.toml:\d+: \[export\] .*rapd.*rapid"):
        scene.load(str(bad))


def _scheduled(case: str) -> RunData:
    """The golden case with a weld schedule: speed, arc data, start / crater dwell and (the
    two-robot cell) a weave."""
    run = CASES[case]()
    seg = next(s for s in run.segments if s.welding)
    weave = {"shape": "zigzag", "amplitude_m": 0.002, "wavelength_m": 0.01,
             "dwell_left_m": 0.0012, "dwell_centre_m": 0.0006, "dwell_right_m": 0.0012} \
        if case == "two_robot" else None
    run.info["weld_schedules"] = [{"segment": seg.name, "speed_m_s": 0.012, "current_a": 165.0,
                                   "voltage_v": 22.5, "wire_feed_m_s": 0.125,
                                   "start_dwell_s": 0.3, "crater_dwell_s": 0.5,
                                   "weave": weave}]
    return run


@pytest.mark.parametrize("case", sorted(CASES))
def test_weld_schedule_golden_files_and_round_trip(case, tmp_path):
    from dualweld_sim.program.check import schedule_mismatches

    run = _scheduled(case)
    desc, texts = render(run)
    for dialect, files in texts.items():
        for fname, text in files.items():
            g = GOLDEN / f"{case}_schedule" / dialect / fname
            if UPDATE:
                g.parent.mkdir(parents=True, exist_ok=True)
                g.write_text(text, encoding="utf-8")
            assert g.read_text(encoding="utf-8") == text, f"{g} differs"
    write_programs(run, lambda n: tmp_path / n)
    for dialect in texts:
        d = registry.get(dialect)
        prog = d.read(tmp_path / d.folder)
        assert schedule_mismatches(run, prog) == []
        ms = prog.tasks[0].moves
        weld = [m for m in ms if m.weld]
        assert all(abs(m.speed - 0.012) < 1e-9 and m.arc.current == 165.0 and
                   m.arc.voltage == 22.5 and abs(m.arc.wire_feed - 0.125) < 1e-9 for m in weld)
        into = ms[ms.index(weld[0]) - 1]
        assert into.dwell_after == pytest.approx(0.3) and weld[-1].dwell_after == \
            pytest.approx(0.5)
        if case == "two_robot":
            # the targets carry the planned weave: weavedata declared, weaving not switched on
            assert all(m.arc.weave is None for m in weld)
            mod = (tmp_path / "rapid" / "T_ROB1.mod").read_text()
            assert "PERS weavedata weave2 := [1,0,10,4,0,1.2,0.6,1.2," in mod or \
                "PERS weavedata weave1 := [1,0,10,4,0,1.2,0.6,1.2," in mod
            assert "\\Weave:=" not in mod
        # the controller holds the robots, welding, for the dwells
        kin = cells.kinematics(run.cell, run.info["kinematics"])
        from dualweld_sim.program.controller import run_program

        n = run.q.shape[1]
        tl = run_program(prog, kin, 0.01, np.ones(n), np.full(n, 3.0))
        w_idx = np.flatnonzero(tl.weld)
        held = np.all(np.abs(np.diff(tl.q[w_idx], axis=0)) < 1e-12, axis=1)
        # at rest, welding: 30 samples at the start, the weld's last sample and 50 more at the
        # end (the dwells at dt = 10 ms)
        assert held[:29].all() and not held[29] and held[-50:].all() and not held[-51]


@pytest.mark.parametrize("case, edit, message", [
    ("two_robot", (r"welddata weld1 := \[12,", "welddata weld1 := [13,"), "weld speed 13"),
    ("two_robot", (r"(seamdata seam1 := \[0,0,\[[^\]]*\],)0\.3,", r"\g<1>0.2,"), "start dwell"),
    ("positioner", (r"CRATER_TIME 0\.5", "CRATER_TIME 0.4"), "crater dwell"),
    ("positioner", (r"CURRENT 165", "CURRENT 170"), "current 170"),
])
def test_a_schedule_other_than_the_plan_is_reported(case, edit, message, tmp_path):
    from dualweld_sim.program.check import schedule_mismatches

    run = _scheduled(case)
    out = write_programs(run, lambda n: tmp_path / n)
    dialect = "krl" if "CRATER" in edit[0] or "CURRENT" in edit[0] else "rapid"
    f = next(p for p in out[dialect] if p.suffix in (".mod", ".dat") and
             re.search(edit[0], p.read_text()))
    f.write_text(re.sub(edit[0], edit[1], f.read_text(), count=1))
    d = registry.get(dialect)
    bad = schedule_mismatches(run, d.read(tmp_path / d.folder))
    assert bad and any(message in b for b in bad), bad


def test_a_fly_by_corner_blends_inside_its_zone(tmp_path):
    """Two straight moves meeting at a right-angle corner: with a fly-by zone the commanded tip
    turns smoothly inside the zone and passes the corner; without one its speed jumps there."""
    from dataclasses import replace

    from dualweld_sim.program.controller import run_program
    from dualweld_sim.program.readback import ReadProgram

    run = _positioner_run()
    write_programs(run, lambda n: tmp_path / n)
    prog = registry.get("krl").read(tmp_path / "krl")
    task = prog.tasks[0]
    ptp = [m for m in task.moves if m.kind == "joint"][:2]
    lin = next(m for m in task.moves if m.kind == "linear")
    P0 = lin.to.pose
    corner, end = P0.copy(), P0.copy()
    corner[:3, 3] += [0.004, 0.0, 0.0]
    end[:3, 3] += [0.004, 0.004, 0.0]
    kin = cells.kinematics(run.cell, run.info["kinematics"])
    n = run.q.shape[1]
    v, r = lin.speed, 0.3e-3

    def tip(zone: float):
        moves = ptp + [lin, replace(lin, to=replace(lin.to, pose=corner), stop=False, zone=zone),
                       replace(lin, to=replace(lin.to, pose=end))]
        p = ReadProgram("krl", (replace(task, moves=tuple(moves), path_accel=np.inf),))
        tl = run_program(p, kin, 0.001, np.full(n, 10.0), np.full(n, 100.0))
        assert not tl.issues and tl.unreached == 0
        return tl.torch[:, :3, 3]

    for zone in (r, 0.0):
        x = tip(zone)
        at_p0 = np.flatnonzero(np.linalg.norm(x - P0[:3, 3], axis=1) < 1e-9)
        x = x[at_p0[-1]:]
        acc = np.linalg.norm(np.diff(x, 2, axis=0), axis=1) / 1e-6
        # distance from the two legs of the corner
        rel = x - corner[:3, 3]
        d = np.minimum(np.where(rel[:, 0] <= 0, np.abs(rel[:, 1]) + np.abs(rel[:, 2]), np.inf),
                       np.where(rel[:, 1] >= 0, np.abs(rel[:, 0]) + np.abs(rel[:, 2]), np.inf))
        d = np.minimum(d, np.linalg.norm(rel, axis=1))
        if zone:
            blended_acc = acc.max()
            assert d.max() <= r                              # inside the zone
            assert np.min(np.linalg.norm(rel, axis=1)) < 1e-6     # passes the corner
        else:
            assert d.max() < 1e-9                            # exactly on the legs
            # the speed turns by 90 deg in one sample: v sqrt(2) / dt
            assert acc.max() > 0.5 * v * np.sqrt(2) / 1e-3
    # X = A + s(B - A) over the window 2 r / v with the quintic step s: X'' = dv / (2 r / v)
    # (2 s' + s'' (s - 1/2)) in the step's own variable, at most 3.75 (at the middle), dv =
    # v sqrt(2) for the right angle
    peak = 3.75 * np.sqrt(2) * v * v / (2 * r)
    assert 0.9 * peak <= blended_acc <= 1.05 * peak
