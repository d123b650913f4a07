"""Bad input to `dualweld run` and `dualweld calibrate`: exit 2, one clear line on stderr, no
traceback, nothing written. Each case is a hand edit an engineer could make to a good file.

``SCENE_CASES`` and ``CALIBRATE_CASES`` are tables (id, content, expected message parts); run
``python tests/test_bad_input.py`` to print what each one gets.
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

from dualweld_sim import robots
from dualweld_sim.cli import main

HERE = Path(__file__).resolve().parent
SCENES = HERE.parent / "scenes"
CAL_CSV = SCENES / "zhang2012_calibration.csv"
#: the bundled seam-2 scene with its calibration file named absolutely (it is copied elsewhere)
BASE = (SCENES / "zhang2012_seam2.toml").read_text().replace(
    '"zhang2012_calibration.csv"', json.dumps(str(CAL_CSV)))
CAL_TEXT = CAL_CSV.read_text()


def sub(old: str, new: str, text: str = BASE) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def drop_table(name: str, text: str = BASE) -> str:
    out = re.sub(rf"^\[{name}\]\n(?:(?!\[).*\n)*", "", text, count=1, flags=re.M)
    assert out != text
    return out


def cal_rows(**edits: str) -> str:
    """The bundled touch-point CSV with cells replaced: edits like P1__r1_q2_deg="100"."""
    lines = CAL_TEXT.splitlines()
    header = lines[0].split(",")
    rows = [ln.split(",") for ln in lines[1:]]
    for key, value in edits.items():
        point, col = key.split("__")
        row = next(r for r in rows if r[0] == point)
        row[header.index(col)] = value
    return "\n".join(",".join(r) for r in [header] + rows) + "\n"


@dataclass(frozen=True)
class Case:
    id: str
    content: str | bytes | None       # None: no such file; "DIR": a directory; "DEV": /dev/null
    expect: tuple[str, ...]           # substrings of the stderr line
    line_of: str | None = None        # the message names the line of the first line with this
    csv: str | None = None            # a touch-point CSV written next to the scene as cal.csv
    args: tuple[str, ...] = ()


_SPEED = "speed_mm_s = 16.0"
SCENE_CASES: list[Case] = [
    Case("missing_file", None, ("scene file not found",)),
    Case("directory", "DIR", ("is a directory",)),
    Case("device", "DEV", ("scene file /dev/null is not a regular file",)),
    Case("empty_file", "", ("missing table [robots]",)),
    Case("binary_bytes", bytes(range(256)) * 4, ("not UTF-8",)),
    Case("broken_toml_value", sub(_SPEED, "speed_mm_s = 16.0.0"), ("broken TOML", "column"),
         "speed_mm_s = 16.0.0"),
    Case("broken_toml_unclosed_string", sub('name = "zhang2012_seam2"', 'name = "zhang2012_seam2'),
         ("broken TOML",), 'name = "zhang2012_seam2'),
    Case("broken_toml_duplicate_key", sub(_SPEED, _SPEED + "\nspeed_mm_s = 17.0"),
         ("broken TOML", "overwrite"), "speed_mm_s = 17.0"),
    Case("broken_toml_deep_nesting", BASE.replace("[scene]", "x = " + "[" * 3000 + "]" * 3000
                                                  + "\n[scene]"), ("nested too deeply",)),
    Case("unknown_key_misspelt", sub(_SPEED, "sped_mm_s = 16.0"),
         ('[weld] unknown key "sped_mm_s"', 'did you mean "speed_mm_s"?'), "sped_mm_s"),
    Case("unknown_table_misspelt", sub("[weld]", "[weldd]"),
         ('[top level] unknown key "weldd"', 'did you mean "weld"?'), "[weldd]"),
    Case("unknown_key_far_from_any", sub("fps = 30", "fps = 30\ncolour = \"red\""),
         ('[output] unknown key "colour"', "valid: fps, height, html, plots, video, width"), "colour"),
    Case("string_for_number", sub(_SPEED, 'speed_mm_s = "fast"'),
         ('[weld] speed_mm_s must be a finite number, got "fast"',), "speed_mm_s"),
    Case("expression_is_not_evaluated", sub(_SPEED, 'speed_mm_s = "8 * 2"'),
         ('speed_mm_s must be a finite number, got "8 * 2"',), "speed_mm_s"),
    Case("bool_for_number", sub(_SPEED, "speed_mm_s = true"),
         ("speed_mm_s must be a finite number, got true",), "speed_mm_s"),
    Case("date_for_number", sub(_SPEED, "speed_mm_s = 1979-05-27"),
         ("speed_mm_s must be a finite number, got 1979-05-27",), "speed_mm_s"),
    Case("nan", sub(_SPEED, "speed_mm_s = nan"), ("speed_mm_s must be a finite number, got nan",),
         "speed_mm_s"),
    Case("huge_integer", sub(_SPEED, "speed_mm_s = 1" + "0" * 400),
         ("speed_mm_s must be a finite number, got 1000",), "speed_mm_s"),
    Case("integer_too_long_for_python", sub(_SPEED, "speed_mm_s = " + "9" * 5000),
         ("broken TOML: number too long",), "speed_mm_s"),
    Case("inf_in_vector", sub("spot_mm = [1000.0, 600.0, 300.0]", "spot_mm = [inf, 600.0, 300.0]"),
         ("spot_mm must be a list of 3 finite numbers, got [inf, 600.0, 300.0]",), "spot_mm"),
    Case("vector_too_short", sub("spot_mm = [1000.0, 600.0, 300.0]", "spot_mm = [1000.0, 600.0]"),
         ("spot_mm must be a list of 3 finite numbers",), "spot_mm"),
    Case("number_for_table", "sim = 5\n" + drop_table("sim"), ("[sim] must be a table, got 5",)),
    Case("speed_zero", sub(_SPEED, "speed_mm_s = 0.0"),
         ("speed_mm_s = 0.0 is outside [0.1, 500]",), "speed_mm_s"),
    Case("speed_too_high", sub(_SPEED, "speed_mm_s = 5000"),
         ("speed_mm_s = 5000 is outside [0.1, 500]",), "speed_mm_s"),
    Case("travel_angle_90", sub("travel_angle_deg = 0.0", "travel_angle_deg = 90.0"),
         ("travel_angle_deg = 90.0 is outside [-45, 45]",), "travel_angle_deg"),
    Case("rpy_720", sub("torch_rpy_deg = [0.0, -45.0, 0.0]", "torch_rpy_deg = [0.0, -45.0, 720]"),
         ("torch_rpy_deg[2] = 720 is outside [-360, 360]",), "torch_rpy_deg"),
    Case("spot_1km", sub("spot_mm = [1000.0, 600.0, 300.0]", "spot_mm = [1e6, 600.0, 300.0]"),
         ("spot_mm[0] = 1000000.0 is outside [-100000, 100000]",), "spot_mm"),
    Case("zero_diameter_zero_length_seam", sub("diameter_mm = 200.0", "diameter_mm = 0.0"),
         ("diameter_mm = 0.0 is outside [1, 10000]",), "diameter_mm"),
    Case("wall_thicker_than_pipe", sub("wall_mm = 8.0", "wall_mm = 150.0"),
         ("wall_mm (150) must be smaller than half of diameter_mm (200)",), "wall_mm"),
    Case("pipe_wider_than_bend", sub("diameter_mm = 200.0", "diameter_mm = 700.0"),
         ("diameter_mm (700) must be smaller than twice bend_radius_mm (300)",), "diameter_mm"),
    Case("mitres_not_increasing",
         sub("mitre_angles_deg = [15.0, 45.0, 75.0]", "mitre_angles_deg = [45.0, 15.0, 75.0]"),
         ("mitre_angles_deg must increase strictly within (0, 90)",), "mitre_angles_deg"),
    Case("mitre_4", sub("mitre = 2 ", "mitre = 4 "), ("[seam] mitre = 4 is outside [1, 3]",),
         "mitre = 4"),
    Case("mitre_float", sub("mitre = 2 ", "mitre = 2.0 "),
         ("[seam] mitre must be an integer, got 2.0",), "mitre = 2.0"),
    Case("arcs_3", sub("arcs = [1, 2]", "arcs = [1, 3]"),
         ("arcs must be a non-empty list of distinct arcs from [1, 2], got [1, 3]",), "arcs ="),
    Case("arcs_empty", sub("arcs = [1, 2]", "arcs = []"), ("arcs must be a non-empty list",),
         "arcs ="),
    Case("alpha_60", sub("alpha_deg = 15.0", "alpha_deg = 60.0"),
         ("alpha_deg = 60.0 is outside [0, 45]",), "alpha_deg"),
    Case("dt_zero", sub("dt_s = 0.01", "dt_s = 0"), ("dt_s = 0 is outside [0.0001, 0.1]",), "dt_s"),
    Case("accel_zero",
         sub("max_accel_deg_s2 = [180.0, 180.0, 180.0, 220.0, 220.0, 400.0]",
             "max_accel_deg_s2 = [180.0, 0.0, 180.0, 220.0, 220.0, 400.0]"),
         ("max_accel_deg_s2 must be > 0 for every joint",), "max_accel_deg_s2"),
    Case("width_fraction", sub("width = 960", "width = 960.5"),
         ("[output] width must be an integer, got 960.5",), "width"),
    Case("video_yes", sub("video = true", 'video = "yes"'),
         ('[output] video must be true or false, got "yes"',), "video"),
    Case("home_beyond_joint_limit", sub("floor_z_mm", "r1_home_deg = [0, 75, 0, 0, 0, 0]\nfloor_z_mm"),
         ("r1_home_deg: joint 2 = 75 deg is outside its range [-120, 70] deg",), "r1_home_deg"),
    Case("unknown_robot", sub('model = "zhang2012_arm"', 'model = "kuka_kr16"'),
         ('unknown robot model "kuka_kr16"', f"(available: {', '.join(robots.names(cell='zhang2012'))})"),
         "model"),
    Case("misspelt_robot", sub('model = "zhang2012_arm"', 'model = "zhang2012arm"'),
         ('did you mean "zhang2012_arm"?',), "model"),
    Case("unknown_seam_type", sub('type = "mitre_oval"', 'type = "spline"'),
         ('unknown seam type "spline"', "available: mitre_oval"), 'type = "spline"'),
    Case("unknown_workpiece", sub('type = "bent_pipe"', 'type = "tee"'),
         ('unknown workpiece type "tee"', "available: bent_pipe"), 'type = "tee"'),
    Case("unknown_cell", sub('cell = "zhang2012"', 'cell = "zhang2013"'),
         ('unknown cell "zhang2013"', 'did you mean "zhang2012"', "my2019_positioner"), "cell"),
    Case("name_with_control_char", sub('name = "zhang2012_seam2"', 'name = "seam\\u0007two"'),
         ("without control characters",), "name ="),
    Case("missing_key", sub("spot_mm = [1000.0, 600.0, 300.0]\n", ""),
         ('[weld] missing key "spot_mm"',), "[weld]"),
    Case("missing_table", drop_table("weld"), ("missing table [weld]",)),
    Case("calibration_and_pose", sub("floor_z_mm", "T_R1_R2_xyz_mm = [1700, 1650, 0]\nfloor_z_mm"),
         ("give either calibration or T_R1_R2_xyz_mm/_rpy_deg, not both",), "calibration ="),
    Case("no_robot2_base",
         re.sub(r"^(calibration|tool1_mm|tool2_mm) = .*\n", "", BASE, flags=re.M),
         ("give Robot2's base in R1",), "[robots]"),
    Case("calibration_tool_without_calibration",
         re.sub(r"^calibration = .*\n", "T_R1_R2_xyz_mm = [1700, 1650, 0]\n", BASE, flags=re.M),
         ("tool1_mm is the calibration tool and only applies with calibration",), "tool1_mm"),
    Case("calibration_file_missing",
         sub(json.dumps(str(CAL_CSV)), '"nope.csv"'), ('calibration file "nope.csv" not found',),
         "calibration ="),
    Case("calibration_repeated_points", sub(json.dumps(str(CAL_CSV)), '"cal.csv"'),
         ("calibration cal.csv:", "repeated touch points: P1 and P3"), "calibration =",
         csv=cal_rows(**{f"P3__{c}": v for c, v in zip(CAL_TEXT.splitlines()[0].split(",")[1:],
                                                       CAL_TEXT.splitlines()[1].split(",")[1:])})),
    Case("calibration_joint_out_of_range", sub(json.dumps(str(CAL_CSV)), '"cal.csv"'),
         ("Robot1 joint 2 at P1 = 100 deg is outside its range [-120, 70] deg",), "calibration =",
         csv=cal_rows(P1__r1_q2_deg="100")),
    Case("calibration_not_a_number", sub(json.dumps(str(CAL_CSV)), '"cal.csv"'),
         ("line 2, point 'P1', column r2_q3_deg: 'x' is not a number",), "calibration =",
         csv=cal_rows(P1__r2_q3_deg="x")),
]


# --- seams from geometry: the mesh workpiece and the saddle / polyline / mesh-edge seams ------
WORKPIECES = HERE.parent / "models" / "workpieces"
#: the bundled tee saddle scene with its files named absolutely
TEE = (SCENES / "zhang2012_tee_saddle.toml").read_text().replace(
    '"zhang2012_calibration.csv"', json.dumps(str(CAL_CSV))).replace(
    '"../models/workpieces/', json.dumps(str(WORKPIECES))[:-1] + "/")
_SADDLE = 'type = "saddle"'
_SEAM_TABLE = re.search(r"^\[seam\]\n(?:(?!\[).*\n)*", TEE, flags=re.M).group(0)


def tee(old: str, new: str) -> str:
    return sub(old, new, TEE)


def seam_table(body: str) -> str:
    """The tee scene with its [seam] table replaced."""
    return TEE.replace(_SEAM_TABLE, "[seam]\n" + body + "\n\n", 1)


_MAIN = json.dumps(str(WORKPIECES / "tee_main.stl"))
_BRANCH = json.dumps(str(WORKPIECES / "tee_branch.stl"))
SCENE_CASES += [
    Case("mesh_part_missing", tee(_MAIN, '"nope.stl"'), ('parts file "nope.stl" not found',),
         "parts ="),
    Case("mesh_parts_not_a_list", tee(f"parts = [{_MAIN}, {_BRANCH}]", f"parts = {_MAIN}"),
         ("parts must be a list of 1 to 16 file names",), "parts ="),
    Case("mesh_part_not_a_mesh", tee(_MAIN, json.dumps(str(CAL_CSV))),
         ("parts[0]", "unsupported mesh format (use .stl, .obj, .ply)"), "parts ="),
    Case("mesh_part_twice", tee(_BRANCH, _MAIN), ("parts names the same file twice",), "parts ="),
    Case("mesh_scale_zero", tee("scale = 1.0", "scale = 0"),
         ("scale must be > 0, got 0",), "scale ="),
    Case("bent_pipe_key_on_mesh", tee('type = "mesh"', 'type = "mesh"\nbend_radius_mm = 300'),
         ('bend_radius_mm does not apply to type = "mesh"', 'belongs to type "bent_pipe"'),
         "bend_radius_mm"),
    Case("grip_outside_the_part", tee("T2_in_u_xyz_mm = [", "T2_in_u_xyz_mm = [0, 0, 600] # ["),
         ("not inside the workpiece's section", "grip_diameter_mm"), "T2_in_u_xyz_mm"),
    Case("mitre_seam_on_a_mesh", tee(_SADDLE, 'type = "mitre_oval"'),
         ('type "mitre_oval" does not fit [workpiece] type "mesh"',), 'type = "mitre_oval"'),
    Case("saddle_seam_on_the_bent_pipe", sub('type = "mitre_oval"', _SADDLE),
         ('type "saddle" does not fit [workpiece] type "bent_pipe"',), _SADDLE),
    Case("seam_type_missing_on_a_mesh", tee(_SADDLE + "\n", ""), ('[seam] missing key "type"',),
         "[seam]"),
    Case("mitre_key_on_a_saddle", tee(_SADDLE, _SADDLE + "\narcs = [1, 2]"),
         ('arcs does not apply to type = "saddle"', 'belongs to type "mitre_oval"',
          "valid here:"), "arcs ="),
    Case("pieces_misspelt", tee("pieces = 2", "peices = 2"), ('did you mean "pieces"?',),
         "peices"),
    Case("pieces_zero", tee("pieces = 2", "pieces = 0"), ("pieces = 0 is outside [1, 12]",),
         "pieces ="),
    Case("pieces_fraction", tee("pieces = 2", "pieces = 2.5"),
         ("pieces must be an integer, got 2.5",), "pieces ="),
    Case("saddle_branch_wider_than_main", tee("branch_radius_mm = 75.0", "branch_radius_mm = 150"),
         ("must be less than main_radius_mm = 150",), "branch_radius_mm"),
    Case("saddle_radius_missing", tee("main_radius_mm = 150.0\n", ""),
         ('[seam] missing key "main_radius_mm"',), "[seam]"),
    Case("intersection_same_part_twice",
         seam_table('type = "mesh_intersection"\nparts = [0, 0]\npieces = 2'),
         ("parts must be two different indices into [workpiece] parts (0..1), got [0, 0]",),
         "parts = [0, 0]"),
    Case("intersection_part_out_of_range",
         seam_table('type = "mesh_intersection"\nparts = [0, 2]'),
         ("parts must be two different indices", "got [0, 2]"), "parts = [0, 2]"),
    Case("polyline_csv_missing", seam_table('type = "polyline"\ncsv = "nope.csv"'),
         ('csv file "nope.csv" not found',), "csv ="),
    Case("polyline_csv_without_normals",
         seam_table(f'type = "polyline"\ncsv = {json.dumps(str(CAL_CSV))}'),
         ("missing column(s) x_mm, y_mm, z_mm",), "csv ="),
    Case("polyline_start_on_an_open_seam",
         seam_table('type = "polyline"\ncsv = '
                    + json.dumps(str(WORKPIECES / "scan_seam.csv"))
                    + "\nclosed = false\nstart_near_mm = [0, 0, 0]"),
         ("start_near_mm applies to closed seams only",), "start_near_mm"),
    Case("polyline_smoothing_negative",
         seam_table('type = "polyline"\ncsv = ' + json.dumps(str(WORKPIECES / "scan_seam.csv"))
                    + "\nsmoothing_mm = -1"),
         ("smoothing_mm = -1 is outside [0, 100]",), "smoothing_mm"),
    Case("edge_loop_beyond_the_chains",
         seam_table('type = "mesh_edge"\npart = 0\nloop = 99'),
         ("loop 99 asked, but part 0 has", "edge chains"), "loop = 99"),
    Case("edge_loop_and_near", seam_table('type = "mesh_edge"\nloop = 0\nnear_mm = [0, 0, 0]'),
         ("give either loop or near_mm",), "loop = 0"),
    Case("edge_part_out_of_range", seam_table('type = "mesh_edge"\npart = 3'),
         ("part = 3 is outside [0, 1]",), "part = 3"),
]

def run_case(case: Case, tmp: Path, capsys) -> tuple[int, str, str, Path, str]:
    scene = Path("/dev/null") if case.content == "DEV" else tmp / f"{case.id}.toml"
    if case.content == "DEV":
        pass
    elif case.content == "DIR":
        scene.mkdir()
    elif isinstance(case.content, bytes):
        scene.write_bytes(case.content)
    elif case.content is not None:
        scene.write_text(case.content, encoding="utf-8")
    if case.csv is not None:
        (tmp / "cal.csv").write_text(case.csv)
    out = tmp / f"out_{case.id}"
    code = main(["run", str(scene), "--out", str(out), "--no-video", *case.args])
    cap = capsys.readouterr()
    return code, cap.out, cap.err, out, scene.name


@pytest.mark.parametrize("case", SCENE_CASES, ids=[c.id for c in SCENE_CASES])
def test_bad_scene_exits_2_with_one_clear_line(case, tmp_path, capsys):
    code, out, err, out_dir, name = run_case(case, tmp_path, capsys)
    assert code == 2, err
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err                      # one line, so no traceback either
    msg = lines[0]
    assert msg.startswith("dualweld: error: "), msg
    assert len(msg) < 400, msg
    for part in case.expect:
        assert part in msg, (part, msg)
    if case.content not in (None, "DIR", "DEV"):
        assert name in msg                           # the file is named
    if case.line_of is not None:
        text = case.content if isinstance(case.content, str) else ""
        line = 1 + next(i for i, ln in enumerate(text.splitlines()) if case.line_of in ln)
        assert f"{name}:{line}: " in msg, (line, msg)
    assert not out_dir.exists()                      # nothing written, not even the folder


def test_the_base_scene_itself_loads(tmp_path):
    from dualweld_sim import scene

    p = tmp_path / "base.toml"
    p.write_text(BASE)
    sc = scene.load(p)
    assert sc.weld.speed == pytest.approx(0.016) and sc.seam_index == 2
    assert sc.T_R1_R2_source == "calibrated from zhang2012_calibration.csv (three_point)"


def test_nothing_in_a_scene_is_evaluated(tmp_path):
    """Python in a string stays a string: the scene loads, nothing runs."""
    from dualweld_sim import scene

    marker = tmp_path / "PWNED"
    code = f"__import__('pathlib').Path({str(marker)!r}).touch()"
    p = tmp_path / "s.toml"
    p.write_text(sub('name = "zhang2012_seam2"', f"name = {json.dumps(code)}")
                 .replace('description = "', f'description = {json.dumps(code)}\n# "', 1))
    sc = scene.load(p)
    assert sc.name == code and sc.description == code
    assert not marker.exists()


def test_no_eval_or_exec_in_the_package():
    """Scene content is data: the package never calls eval, exec or compile on anything."""
    import ast

    import dualweld_sim

    root = Path(dualweld_sim.__file__).parent
    calls = []
    for f in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and \
                    node.func.id in {"eval", "exec", "compile", "__import__"}:
                calls.append(f"{f.relative_to(root)}:{node.lineno} {node.func.id}")
    assert len(list(root.rglob("*.py"))) > 20
    assert calls == []


# --- dualweld calibrate ---------------------------------------------------------------------

def _csv_case(id_: str, text: str | bytes, expect: tuple[str, ...], *args: str) -> Case:
    return Case(id_, text, expect, args=args)


CALIBRATE_CASES: list[Case] = [
    _csv_case("unknown_robot1", CAL_TEXT, ("--robot1: unknown robot 'kuka_kr16'; available "
                                           f"robots: {', '.join(robots.names(cell='zhang2012'))}",),
              "--robot1", "kuka_kr16"),
    _csv_case("tool_far_away", CAL_TEXT, ("--tool1-mm: a tool tip more than 10000 mm",),
              "--tool1-mm=1e6,0,303"),
    _csv_case("tool_overflow", CAL_TEXT, ("--tool2-mm: values must be finite",),
              "--tool2-mm=0,0,1e400"),
    _csv_case("joint_out_of_range", cal_rows(P2__r2_q5_deg="131"),
              ("Robot2 joint 5 at P2 = 131 deg is outside its range [-130, 130] deg",)),
    _csv_case("value_overflows", cal_rows(P1__r1_q1_deg="1e400"),
              ("column r1_q1_deg: '1e400' is not a finite number",)),
    _csv_case("three_identical_points", cal_rows(**{
        f"{p}__{c}": v for p in ("P2", "P3")
        for c, v in zip(CAL_TEXT.splitlines()[0].split(",")[1:],
                        CAL_TEXT.splitlines()[1].split(",")[1:])}),
              ("repeated touch points: P1 and P2",)),
    _csv_case("nul_bytes", CAL_TEXT.replace("P2", "P\x002"), ("contains NUL bytes",)),
    _csv_case("binary", bytes(range(256)), ("not a UTF-8 text file",)),
    _csv_case("only_comments", "# nothing here\n\n", ("file is empty",)),
    _csv_case("too_many_rows", CAL_TEXT.splitlines()[0] + "\n" + "".join(
        f"Q{i}," + ",".join(["0"] * 12) + "\n" for i in range(1001)), ("at most 1000",)),
    Case("directory", "DIR", ("is a directory",)),
    Case("device", "DEV", ("/dev/null: not a regular file",)),
]


@pytest.mark.parametrize("case", CALIBRATE_CASES, ids=[c.id for c in CALIBRATE_CASES])
def test_bad_calibration_input_exits_2_with_one_clear_line(case, tmp_path, capsys):
    p = Path("/dev/null") if case.content == "DEV" else tmp_path / "points.csv"
    if case.content == "DEV":
        pass
    elif case.content == "DIR":
        p.mkdir()
    elif isinstance(case.content, bytes):
        p.write_bytes(case.content)
    else:
        p.write_text(case.content, encoding="utf-8")
    code = main(["calibrate", str(p), "--json", *case.args])
    cap = capsys.readouterr()
    assert code == 2 and cap.out == ""
    lines = cap.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("dualweld: error: "), cap.err
    for part in case.expect:
        assert part in lines[0], (part, lines[0])


def test_out_dir_that_is_a_file_is_bad_input(tmp_path, capsys):
    """A run that cannot write its outputs exits 2 before any work and touches nothing."""
    scene = tmp_path / "far.toml"
    scene.write_text(sub("spot_mm = [1000.0, 600.0, 300.0]", "spot_mm = [4000.0, 0.0, 300.0]"))
    out = tmp_path / "out"
    out.write_text("not a folder")
    code = main(["run", str(scene), "--out", str(out), "--no-video"])
    err = capsys.readouterr().err
    assert code == 2
    assert f"dualweld: error: --out {out}: exists and is not a folder" in err
    assert "Traceback" not in err
    assert out.read_text() == "not a folder"


def test_file_system_refusal_is_exit_2_in_one_line(monkeypatch, capsys):
    import dualweld_sim.run_command as rc

    def refuse(args):
        raise PermissionError(13, "Permission denied", "/srv/ci/out/report.json")

    monkeypatch.setattr(rc, "run", refuse)
    assert main(["run"]) == 2
    assert capsys.readouterr().err == ("dualweld: error: /srv/ci/out/report.json: Permission "
                                       "denied\n")


@pytest.mark.parametrize("verbose", [False, True])
def test_internal_error_is_exit_3_in_one_line(monkeypatch, capsys, verbose):
    """A bug is not bad input and not a failed check: exit 3, one line (-v adds the trace)."""
    import dualweld_sim.run_command as rc

    def bug(args):
        return {}["missing"]

    monkeypatch.setattr(rc, "run", bug)
    assert main((["-v"] if verbose else []) + ["run"]) == 3
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert last.startswith("dualweld: internal error: KeyError: 'missing'")
    if verbose:
        assert "Traceback" in err
    else:
        assert err.count("\n") == 1 and "run with -v for the traceback" in err


def _print_table() -> None:  # pragma: no cover - for the closing note
    import contextlib
    import io
    import tempfile

    class Cap:
        def readouterr(self):
            class R:
                pass
            r = R()
            r.out, r.err = self.out.getvalue(), self.err.getvalue()
            self.out.seek(0), self.out.truncate(), self.err.seek(0), self.err.truncate()
            return r

    cap = Cap()
    cap.out, cap.err = io.StringIO(), io.StringIO()
    with tempfile.TemporaryDirectory() as d:
        for case in SCENE_CASES:
            with contextlib.redirect_stdout(cap.out), contextlib.redirect_stderr(cap.err):
                code, _, err, _, _ = run_case(case, Path(d), cap)
            print(f"| run | {case.id} | {code} | {err.strip()} |")
        for case in CALIBRATE_CASES:
            p = Path("/dev/null") if case.content == "DEV" else Path(d) / f"{case.id}.csv"
            if case.content == "DEV":
                pass
            elif case.content == "DIR":
                p.mkdir()
            elif isinstance(case.content, bytes):
                p.write_bytes(case.content)
            else:
                p.write_text(case.content, encoding="utf-8")
            with contextlib.redirect_stdout(cap.out), contextlib.redirect_stderr(cap.err):
                code = main(["calibrate", str(p), "--json", *case.args])
            print(f"| calibrate | {case.id} | {code} | {cap.readouterr().err.strip()} |")


if __name__ == "__main__":  # pragma: no cover
    _print_table()
