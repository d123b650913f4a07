"""Base-frame calibration (Zhang & Ouyang 2012, Sect. 2.2 / 5.1, Tables 2 and 3) and its CLI."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dualweld_sim import robots
from dualweld_sim.calibration import (
    calibrate,
    calibrate_joints,
    fit_tool,
    least_squares,
    load_positions,
    load_touch_points,
    residuals,
    three_point,
    tool_tip_positions,
)
from dualweld_sim.calibration.command import DEFAULT_TOOL1_MM, DEFAULT_TOOL2_MM
from dualweld_sim.calibration.methods import circle_centre, transform
from dualweld_sim.calibration.touch_points import TOUCH_POINT_COLUMNS
from dualweld_sim.cli import main
from dualweld_sim.errors import InputError

SCENES = Path(__file__).resolve().parents[1] / "scenes"
POINTS_CSV = SCENES / "zhang2012_calibration.csv"
POSITIONS_CSV = SCENES / "zhang2012_calibration_positions.csv"
TOOL1_M = np.array(DEFAULT_TOOL1_MM) * 1e-3
TOOL2_M = np.array(DEFAULT_TOOL2_MM) * 1e-3

#: eq. (19) as printed (mm)
T_EQ19_MM = np.array([[0, -1, 0, 1700], [-1, 0, 0, 1650], [0, 0, -1, 0], [0, 0, 0, 1]], float)
#: what the measured data give (mm): R2's z axis is +z of R1
T_OURS_MM = np.array([[0, 1, 0, 1700], [-1, 0, 0, 1650], [0, 0, 1, 0], [0, 0, 0, 1]], float)


def mm_to_m(T_mm: np.ndarray) -> np.ndarray:
    T = T_mm.copy()
    T[:3, 3] *= 1e-3
    return T


def rot_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    c = (np.trace(Ra.T @ Rb) - 1) / 2
    return float(np.arccos(np.clip(c, -1, 1)))


@pytest.fixture(scope="module")
def arm():
    return robots.get("zhang2012_arm")


@pytest.fixture(scope="module")
def table():
    return load_touch_points(POINTS_CSV)


@pytest.fixture(scope="module")
def positions():
    return load_positions(POSITIONS_CSV)


@pytest.fixture(scope="module")
def table_cal(arm, table):
    return calibrate_joints(table.q_r1, table.q_r2, TOOL1_M, TOOL2_M, arm, arm, table.names)


# --- the paper's data ----------------------------------------------------------------------------

def test_bundled_files_match_each_other(table, positions):
    assert table.names == positions.names == ("P1", "P2", "P3")
    assert POINTS_CSV.read_text().splitlines()[0] == ",".join(TOUCH_POINT_COLUMNS)
    assert np.allclose(np.rad2deg(table.q_r2[:, 0]), [0, -45, -80])


def test_tool_offsets_derived_from_tables(arm, table, positions):
    fit1 = fit_tool(arm, table.q_r1, positions.p_R1)
    fit2 = fit_tool(arm, table.q_r2, positions.p_R2)
    assert np.allclose(fit1.tool_m * 1e3, DEFAULT_TOOL1_MM, atol=0.011)
    assert np.allclose(fit2.tool_m * 1e3, DEFAULT_TOOL2_MM, atol=0.011)
    assert fit1.residuals_m.max() < 0.02e-3 and fit2.residuals_m.max() < 0.02e-3


def test_fk_plus_tool_matches_table_positions(arm, table, positions):
    p1 = tool_tip_positions(arm, table.q_r1, TOOL1_M)
    p2 = tool_tip_positions(arm, table.q_r2, TOOL2_M)
    assert np.all(np.linalg.norm(p1 - positions.p_R1, axis=1) < 0.05e-3)
    assert np.all(np.linalg.norm(p2 - positions.p_R2, axis=1) < 0.05e-3)


def test_calibration_maps_robot2_points_onto_robot1(table_cal, positions):
    cal, p_R1, p_R2 = table_cal
    assert cal.method == "three_point"
    assert cal.residuals_m.shape == (3,)
    assert np.all(cal.residuals_m < 0.05e-3)
    assert np.allclose(residuals(cal.T_R1_R2, p_R1, p_R2), cal.residuals_m)
    # and the tables' printed positions too
    assert np.all(residuals(cal.T_R1_R2, positions.p_R1, positions.p_R2) < 0.05e-3)
    # the result is T_OURS: rotation within 1e-4 rad, origin within 0.05 mm
    assert rot_angle(cal.T_R1_R2[:3, :3], T_OURS_MM[:3, :3]) < 1e-4
    assert np.allclose(cal.T_R1_R2[:3, 3], T_OURS_MM[:3, 3] * 1e-3, atol=0.05e-3)


def test_printed_eq19_fails_and_ours_passes(positions):
    bad = residuals(mm_to_m(T_EQ19_MM), positions.p_R1, positions.p_R2)
    assert np.all(bad > 0.79)  # every point at least ~800 mm off
    assert np.allclose(T_EQ19_MM[:3, :3] @ [1200, 0, -400] + T_EQ19_MM[:3, 3], [1700, 450, 400])
    good = residuals(mm_to_m(T_OURS_MM), positions.p_R1, positions.p_R2)
    assert np.all(good < 0.05e-3)


def test_sect51_typo_p3_y(positions):
    o3 = circle_centre(positions.p_R1)
    assert np.allclose(o3 * 1e3, [1700, 1650, -400], atol=0.01)
    r_table = np.linalg.norm(positions.p_R1[2] - o3) * 1e3
    r_text = np.linalg.norm(np.array([518.228, 1141.624, -400]) * 1e-3 - o3) * 1e3
    assert abs(r_table - 1200) < 0.01 and abs(r_text - 1200) > 80  # 1286.5 mm


def test_three_point_and_least_squares_agree_on_table(table_cal):
    cal, p_R1, p_R2 = table_cal
    ls = least_squares(p_R1, p_R2)
    assert ls.method == "least_squares"
    assert np.all(ls.residuals_m < 0.05e-3)
    assert rot_angle(cal.T_R1_R2[:3, :3], ls.T_R1_R2[:3, :3]) < 1e-4
    assert np.linalg.norm(cal.T_R1_R2[:3, 3] - ls.T_R1_R2[:3, 3]) < 0.1e-3


def test_three_point_refuses_non_joint1_motion(table_cal, table):
    _, p_R1, p_R2 = table_cal
    q = table.q_r2.copy()
    q[1, 2] += np.deg2rad(1.0)
    with pytest.raises(InputError, match="joint 3"):
        three_point(p_R1, p_R2, q)
    assert calibrate(p_R1, p_R2, q).method == "least_squares"
    assert calibrate(p_R1, p_R2).method == "least_squares"


def random_transform(rng) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] *= -1
    return transform(Q, rng.uniform(-3, 3, size=3))


def test_least_squares_recovers_random_transform(arm):
    rng = np.random.default_rng(12)
    T = random_transform(rng)
    q = rng.uniform(arm.limits.lower, arm.limits.upper, size=(10, 6))
    p_R2 = tool_tip_positions(arm, q, np.array([0.01, -0.02, 0.2]))
    p_R1 = p_R2 @ T[:3, :3].T + T[:3, 3]
    cal = calibrate(p_R1, p_R2, q)
    assert cal.method == "least_squares"
    assert np.allclose(cal.T_R1_R2, T, atol=1e-9)
    assert np.all(cal.residuals_m < 1e-9)


def test_three_point_general_tip_position(arm):
    # a POSITIVE joint-1 rotation (the table's is negative: both senses of w are covered), a tip
    # off R2's x axis (phi1 != 0) and a random base: exact recovery
    rng = np.random.default_rng(3)
    T = random_transform(rng)
    q = np.tile(np.deg2rad([20.0, -50, 30, 40, 60, 10]), (3, 1))
    q[:, 0] += np.deg2rad([0.0, 35.0, 110.0])
    p_R2 = tool_tip_positions(arm, q, np.array([0.03, 0.01, 0.25]))
    p_R1 = p_R2 @ T[:3, :3].T + T[:3, 3]
    cal = calibrate(p_R1, p_R2, q)
    assert cal.method == "three_point"
    assert np.allclose(cal.T_R1_R2, T, atol=1e-9)


# --- the command ---------------------------------------------------------------------------------

def test_cli_json(capsys):
    assert main(["calibrate", str(POINTS_CSV), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"T_R1_R2", "residuals_mm", "method"} <= set(out)
    assert out["method"] == "three_point"
    assert np.array(out["T_R1_R2"]).shape == (4, 4)
    assert len(out["residuals_mm"]) == 3 and max(out["residuals_mm"]) < 0.05
    assert np.allclose(out["T_R1_R2"], mm_to_m(T_OURS_MM), atol=0.05e-3)


def test_cli_summary(capsys):
    assert main(["calibrate", str(POINTS_CSV)]) == 0
    out = capsys.readouterr().out
    assert "three_point" in out and "1699.9" in out and "303" in out and "210" in out


def test_cli_tool_option_changes_result(capsys):
    assert main(["calibrate", str(POINTS_CSV), "--json", "--tool1-mm=0,0,313"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert max(out["residuals_mm"]) > 1.0 and out["tool1_mm"] == [0, 0, 313]


def write_csv(path: Path, header: list[str], rows: list[list[str]]) -> Path:
    path.write_text("\n".join(",".join(r) for r in [header] + rows) + "\n")
    return path


def table_rows() -> tuple[list[str], list[list[str]]]:
    lines = POINTS_CSV.read_text().splitlines()
    return lines[0].split(","), [ln.split(",") for ln in lines[1:]]


def collinear_rows(arm, table) -> list[list[str]]:
    """Joint angles of both robots touching at three points on a line (IK, fixed orientation)."""
    rows = []
    T1, T2 = arm.fk(table.q_r1[0]), arm.fk(table.q_r2[0])
    for k, s in enumerate((0.0, 0.05, 0.1)):
        qs = []
        for T, q0 in ((T1, table.q_r1[0]), (T2, table.q_r2[0])):
            Tk = T.copy()
            Tk[:3, 3] += s * np.array([1.0, 0.0, 0.0])
            qs.append(arm.ik(Tk, q0)[0])
        rows.append([f"L{k}"] + [f"{v:.9f}" for v in np.rad2deg(np.concatenate(qs))])
    return rows


def bad_input_cases(tmp_path: Path, arm, table) -> dict[str, tuple[list[str], str]]:
    header, rows = table_rows()
    cases: dict[str, tuple[list[str], str]] = {}

    def csv_case(name, hdr, rws, expect, extra=()):
        p = write_csv(tmp_path / f"{name}.csv", hdr, rws)
        cases[name] = (["calibrate", str(p), *extra], expect)

    csv_case("two_points", header, rows[:2], "at least 3")
    csv_case("repeated", header, [rows[0], rows[1], ["P3"] + rows[0][1:]], "repeated")
    csv_case("collinear", header, collinear_rows(arm, table), "collinear")
    csv_case("nan", header, [rows[0], rows[1][:8] + ["nan"] + rows[1][9:], rows[2]],
             "column r2_q2_deg")
    csv_case("inf", header, [rows[0], rows[1], rows[2][:3] + ["inf"] + rows[2][4:]],
             "not a finite")
    csv_case("wrong_column", [h.replace("r1_q1_deg", "r1_q1_rad") for h in header], rows,
             "r1_q1_rad")
    csv_case("missing_column", header[:-1], [r[:-1] for r in rows], "missing column(s) r2_q6_deg")
    csv_case("non_numeric", header, [rows[0], rows[1][:9] + ["abc"] + rows[1][10:], rows[2]],
             "point 'P2', column r2_q3_deg")
    csv_case("short_row", header, [rows[0], rows[1][:-1], rows[2]], "expected 13 fields")
    csv_case("header_only", header, [], "no data rows")
    csv_case("bad_tool_count", header, rows, "--tool1-mm", ("--tool1-mm", "1,2"))
    csv_case("bad_tool_text", header, rows, "--tool2-mm", ("--tool2-mm", "a,b,c"))
    csv_case("bad_tool_nan", header, rows, "--tool2-mm", ("--tool2-mm", "nan,0,210"))
    (tmp_path / "empty.csv").write_text("")
    cases["empty"] = (["calibrate", str(tmp_path / "empty.csv")], "empty")
    cases["missing_file"] = (["calibrate", str(tmp_path / "nope.csv")], "not found")
    return cases


def test_collinear_helper_really_is_collinear(arm, table, tmp_path):
    header, _ = table_rows()
    tp = load_touch_points(write_csv(tmp_path / "c.csv", header, collinear_rows(arm, table)))
    p = tool_tip_positions(arm, tp.q_r1, TOOL1_M)
    assert np.allclose(np.diff(p, axis=0), [[0.05, 0, 0]] * 2, atol=1e-9)


def test_cli_bad_inputs_exit_2(arm, table, tmp_path, capsys):
    cases = bad_input_cases(tmp_path, arm, table)
    for name, (argv, expect) in cases.items():
        code = main(argv)
        cap = capsys.readouterr()
        assert code == 2, name
        assert cap.out == "", name
        msg = cap.err.strip()
        assert msg.startswith("dualweld: error:") and "\n" not in msg, (name, msg)
        assert expect in msg, (name, msg)
        assert "Traceback" not in cap.err


def test_library_refuses_bad_arrays():
    p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    with pytest.raises(InputError, match="at least 3"):
        least_squares(p[:2], p[:2])
    with pytest.raises(InputError, match="non-finite"):
        least_squares(p, np.array([[0.0, 0, 0], [1, 0, np.nan], [0, 1, 0]]))
    with pytest.raises(InputError, match="shape"):
        least_squares(p[:, :2], p[:, :2])
    with pytest.raises(InputError, match="collinear"):
        line = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
        least_squares(line, line + [0, 0, 1])
