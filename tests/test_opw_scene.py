"""A scene robot given by its OPW parameters (``[robots] r2_opw = {...}`` or
``[robots.r2_opw]``): it plans exactly as the registered arm of the same parameters, its
generated MuJoCo model's flange is its FK, ``scene check`` says which IK it gets, and a bad table
is refused in one line naming the scene file, line and key."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from dualweld_sim import robots, scene
from dualweld_sim.errors import InputError
from dualweld_sim.robots import opw

ROOT = Path(__file__).resolve().parents[1]
KEY = "abb_irb2400_10"


def _table_text(sep: str = ", ", **over) -> str:
    """The registered abb_irb2400_opw as a scene's OPW table (mm, deg)."""
    p, lim = opw.OPW_EXAMPLES[KEY], opw.BUNDLED_LIMITS[KEY]
    t = {f"{k}_mm": getattr(p, k) * 1e3 for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4")}
    t.update(offsets_deg=np.rad2deg(p.offset).tolist(), signs=[int(s) for s in p.signs],
             lower_deg=np.rad2deg(lim.lower).tolist(), upper_deg=np.rad2deg(lim.upper).tolist(),
             speed_deg_s=np.rad2deg(lim.max_speed).tolist())
    t.update(over)
    return sep.join(f"{k} = {v!r}" for k, v in t.items() if v is not None)


def _scene(tmp_path: Path, r2_lines: str, name: str = "scene.toml") -> Path:
    """The bundled KR 16-2 + IRB 2400 scene with r2 replaced by ``r2_lines``."""
    text = (ROOT / "scenes/zhang2012_kr16_irb2400.toml").read_text()
    text = text.replace('"../models/', f'"{ROOT}/models/')
    text = re.sub(r'r2_model = ".*"\n', r2_lines.replace("\\", "\\\\") + "\n", text)
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def two_scenes(tmp_path_factory):
    d = tmp_path_factory.mktemp("opw_scene")
    return (scene.load(_scene(d, f"r2_opw = {{ {_table_text()} }}", "opw.toml")),
            scene.load(_scene(d, 'r2_model = "abb_irb2400_opw"', "registered.toml")))


def test_opw_scene_robot_plans_as_the_registered_arm(two_scenes):
    """Same parameters, same plan: every planned joint value of both robots equal to 1e-12 rad
    (the table's degrees convert back to the registered radians to round-off)."""
    from dualweld_sim.cells.zhang2012.planner import plan_pass

    by_table, registered = two_scenes
    assert by_table.robot2.is_opw and registered.robot2.name == "abb_irb2400_opw"
    a1, a2 = by_table.arms
    assert isinstance(a2, opw.OpwArm) and a2.opw == opw.OPW_EXAMPLES[KEY]
    plans = [plan_pass(sc, *sc.arms[:1], arm2=sc.arms[1]) for sc in two_scenes]
    assert all(p.failure is None for p in plans), [p.failure for p in plans]
    assert plans[0].q.shape == plans[1].q.shape and plans[0].q.shape[0] > 3000
    assert np.abs(plans[0].q - plans[1].q).max() < 1e-12
    assert [s.name for s in plans[0].segments] == [s.name for s in plans[1].segments]


def test_opw_scene_robot_generated_model_flange_is_its_fk(two_scenes):
    from dualweld_sim.sim.flange_check import flange_error

    src = two_scenes[0].robot2
    arm = src.load()
    model = src.mjcf().compile()
    q = np.random.default_rng(3).uniform(arm.limits.lower, arm.limits.upper, size=(20, 6))
    dp, da = flange_error(model, [f"joint{i}" for i in range(1, 7)], "flange", arm.fk,
                          np.eye(4), q)
    assert dp < 1e-12 and da < 1e-6   # da: an arccos, round-off ~1e-8
    # the envelope stands clear of the base plane and ends at the flange
    assert model.ngeom > 6 and src.bundled_files() == []
    assert robots.mjcf("abb_irb2400_opw").compile().nq == 6   # registered OPW arms too


def test_scene_check_says_which_ik_the_opw_robot_gets(two_scenes):
    from dualweld_sim.scene_command import describe

    rb = describe(two_scenes[0])["robots"][1]
    assert rb["model"] == "r2_opw" and rb["opw"]["c2"] == pytest.approx(705.0)
    assert rb["ik"].startswith("closed form, all 8 branches (OPW parameters")
    assert describe(two_scenes[1])["robots"][1]["ik"] == rb["ik"]


def test_opw_subtable_form(tmp_path):
    """``[robots.r2_opw]`` as its own table is the same robot."""
    body = _table_text("\n")
    text = _scene(tmp_path, "").read_text().replace("\n[tools]",
                                                    f"\n[robots.r2_opw]\n{body}\n\n[tools]")
    p = tmp_path / "sub.toml"
    p.write_text(text)
    sc = scene.load(p)
    assert sc.robot2.is_opw and sc.robot2.load().opw == opw.OPW_EXAMPLES[KEY]


@pytest.mark.parametrize("lines, pattern", [
    (f"r2_opw = {{ {_table_text(c2_mm=None)} }}", r"r2_opw: opw needs c2_mm"),
    (f"r2_opw = {{ {_table_text(c3_mm=float('nan'))} }}", r"r2_opw: opw c3_mm must be a finite"),
    (f"r2_opw = {{ {_table_text(signs=[1, 1, 2, 1, 1, 1])} }}", r"r2_opw: opw signs must be"),
    (f"r2_opw = {{ {_table_text(lower_deg=[0, 0])} }}", r"r2_opw: opw lower_deg must be 6"),
    (f"r2_opw = {{ {_table_text(d4_mm=1.0)} }}", r"r2_opw: unknown opw key\(s\) d4_mm"),
    (f"r2_opw = {{ {_table_text(c2_mm=-705.0)} }}", r"r2_opw: OPW c2 and hypot"),
    ('r2_opw = 3', r"r2_opw: opw must be a table"),
    (f'r2_model = "ur5e"\nr2_opw = {{ {_table_text()} }}', r"give either r2_model or r2_opw"),
    (f'r2_tool_link = "tool0"\nr2_opw = {{ {_table_text()} }}', r"r2_tool_link applies to a "),
])
def test_bad_opw_tables_are_refused_naming_the_key(tmp_path, lines, pattern):
    p = _scene(tmp_path, lines)
    with pytest.raises(InputError) as exc:
        scene.load(p)
    msg = str(exc.value)
    assert "\n" not in msg and re.match(r"scene\.toml:\d+: \[robots\] ", msg), msg
    assert re.search(pattern, msg), msg
    line = int(msg.split(":")[1])
    key = "r2_opw" if "r2_tool_link" not in lines else "r2_tool_link"
    assert key in p.read_text().splitlines()[line - 1], (line, msg)


def test_bad_opw_table_exits_2_with_one_line(tmp_path, capsys):
    from dualweld_sim.cli import main

    p = _scene(tmp_path, f"r2_opw = {{ {_table_text(upper_deg=[-180.0] * 6)} }}")
    assert main(["scene", "check", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "r2_opw: opw lower_deg must be below upper_deg" in err[0]
