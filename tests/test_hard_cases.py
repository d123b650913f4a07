"""Hard cases: wrist singularity on the path, seam at the edge of reach, joints exactly at their
limits, zero-length seams, collinear calibration points; and a seam the robots cannot follow
(exit 1 with the first failure's time, place and cause, the report still written)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dualweld_sim import robots, scene
from dualweld_sim.calibration import calibrate, least_squares, load_touch_points
from dualweld_sim.calibration.methods import MIN_LINE_DISTANCE_M, transform
from dualweld_sim.cli import main
from dualweld_sim.errors import InputError
from dualweld_sim.kinematics.branches import LIMIT_TOL

HERE = Path(__file__).resolve().parent
SCENES = HERE.parent / "scenes"
CAL_CSV = SCENES / "zhang2012_calibration.csv"
BASE = (SCENES / "zhang2012_seam2.toml").read_text().replace(
    '"zhang2012_calibration.csv"', json.dumps(str(CAL_CSV)))


@pytest.fixture(scope="module")
def arm():
    return robots.get("zhang2012_arm")


def pose_errors(arm, q: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    """Largest position (m) and rotation-matrix entry error of FK(q) against T."""
    Tq = arm.fk(q)
    return (float(np.abs(Tq[..., :3, 3] - T[..., :3, 3]).max()),
            float(np.abs(Tq[..., :3, :3] - T[..., :3, :3]).max()))


# --- wrist singularity on the path -----------------------------------------------------------

def test_tracking_through_the_wrist_singularity_is_continuous_and_exact(arm):
    """Joint 5 sweeps -0.2 .. 0.2 rad through 0 (theta4 and theta6 then share one axis): the
    tracked path is the commanded one, without a flip of joints 4 and 6."""
    q0 = np.deg2rad([20.0, -40.0, 60.0, 30.0, 0.0, -50.0])
    Q = np.tile(q0, (201, 1))
    Q[:, 4] = np.linspace(-0.2, 0.2, 201)
    assert np.min(np.abs(Q[:, 4])) < 1e-15                # the path passes the singularity
    T = arm.fk(Q)
    res = arm.track(T, Q[0])
    assert res.ok.all()
    assert res.max_step.max() <= 0.002 * (1 + 1e-9)      # one commanded step, no flip
    assert np.abs(res.q - Q).max() < 1e-9
    ep, er = pose_errors(arm, res.q, T)
    assert ep < 1e-12 and er < 1e-9


def test_ik_at_the_wrist_singularity_keeps_theta4_from_the_reference(arm):
    q = np.deg2rad([20.0, -40.0, 60.0, 30.0, 0.0, -50.0])
    T = arm.fk(q)
    sols = arm.ik(T, q_ref=q)
    assert len(sols) >= 1
    assert np.abs(sols[0] - q).max() < 1e-9              # nearest first: q itself
    ep, er = pose_errors(arm, sols, np.broadcast_to(T, (len(sols), 4, 4)))
    assert ep < 1e-12 and er < 1e-9


def test_ik_is_exact_next_to_the_wrist_singularity(arm):
    rng = np.random.default_rng(7)
    worst = 0.0
    for s5 in (1e-12, 3e-12, 1e-11, 1e-10, 1e-9):
        for _ in range(40):
            q = rng.uniform(arm.limits.lower, arm.limits.upper)
            q[4] = s5
            T = arm.fk(q)
            sols = arm.ik(T)
            worst = max(worst, *pose_errors(arm, sols, np.broadcast_to(T, (len(sols), 4, 4))))
    assert worst < 1e-9, worst


# --- seam at the edge of reach ---------------------------------------------------------------

def _shoulder(arm, q1: float) -> np.ndarray:
    """Joint 2's origin in the base frame (a1 along x1, turned by q1)."""
    a1, d1 = arm.chain.rows[1].a, arm.chain.rows[0].d
    return np.array([a1 * np.cos(q1), a1 * np.sin(q1), d1])


def _moved_out(T: np.ndarray, arm, q1: float, d: float) -> np.ndarray:
    """T moved by d (m) along the line from the shoulder to the wrist centre (d6 = 0)."""
    u = T[:3, 3] - _shoulder(arm, q1)
    T2 = T.copy()
    T2[:3, 3] += d * u / np.linalg.norm(u)
    return T2


def test_fully_stretched_arm_is_the_edge_of_reach(arm):
    """The stretched elbow (theta3 = -atan2(d4, a3)) is reachable by the chain (exactly), 1 mm
    further is not; the stretched joint 3 (-88.4 deg) lies outside Table 1's -70 deg, so the
    arm with its ranges refuses it (an empty solution set, the cause the planner reports as
    joint_range, not reach)."""
    a3, d4 = arm.chain.rows[3].a, arm.chain.rows[3].d
    q = np.array([0.3, -0.4, -np.arctan2(d4, a3), 0.2, 0.5, 0.1])
    T = arm.fk(q)
    qb, reach = arm.ik_branches(T)
    assert reach.any()
    ep, er = pose_errors(arm, qb[reach], np.broadcast_to(T, (int(reach.sum()), 4, 4)))
    assert ep < 1e-9 and er < 1e-9
    assert not arm.ik_branches(_moved_out(T, arm, q[0], 1e-3))[1].any()
    assert np.rad2deg(q[2]) < np.rad2deg(arm.limits.lower[2]) - 18
    assert len(arm.ik(T)) == 0


def test_reach_with_joint_3_exactly_at_its_limit(arm):
    """With joint 3 exactly at -70 deg (its lower limit) the arm is as stretched as its ranges
    allow: the pose is solved with q3 on the limit, 1 mm further out it is refused, 1 mm in
    it is solved again."""
    q = np.array([0.3, -0.4, arm.limits.lower[2], 0.2, 0.5, 0.1])
    T = arm.fk(q)
    sols = arm.ik(T, q_ref=q)
    assert len(sols) and np.abs(sols[0] - q).max() < 1e-9
    assert sols[0][2] >= arm.limits.lower[2]              # clipped onto the limit, not below
    assert len(arm.ik(_moved_out(T, arm, q[0], 1e-3))) == 0
    inner = arm.ik(_moved_out(T, arm, q[0], -1e-3), q_ref=q)
    assert len(inner) and abs(inner[0][2] - q[2]) < np.deg2rad(1.0)


def test_track_reports_the_first_pose_out_of_reach(arm):
    q = np.array([0.3, -0.4, arm.limits.lower[2] + 0.05, 0.2, 0.5, 0.1])
    T = arm.fk(q)
    d = np.linspace(0.0, 0.2, 201)                        # 1 mm steps outwards
    path = np.stack([_moved_out(T, arm, q[0], x) for x in d])
    res = arm.track(path, q)
    first_bad = int(np.argmin(res.ok))
    assert res.ok[:first_bad].all() and not res.ok[first_bad:].any()
    assert 0 < first_bad < len(d)
    # the last tracked sample is within 1 mm of the limit, the first refused one beyond it
    assert res.q[first_bad - 1][2] - arm.limits.lower[2] < np.deg2rad(1.0)


# --- joints exactly at their limits ----------------------------------------------------------

@pytest.mark.parametrize("side", ["lower", "upper"])
def test_ik_returns_joints_exactly_at_their_limits(arm, side):
    lim = getattr(arm.limits, side)
    lo, hi = arm.limits.lower, arm.limits.upper
    mid = (lo + hi) / 2
    for j in range(6):
        q = mid.copy()
        q[j] = lim[j]
        if j != 4:
            q[4] = 0.6                                   # keep the wrist away from theta5 = 0
        assert arm.in_range(q)
        T = arm.fk(q)
        sols = arm.ik(T, q_ref=q)
        assert len(sols), (side, j)
        assert np.abs(sols[0] - q).max() < 1e-9, (side, j, np.rad2deg(sols[0] - q))
        assert np.all(arm.in_range(sols))
    beyond = mid.copy()
    beyond[2] = lim[2] + (2 * LIMIT_TOL if side == "upper" else -2 * LIMIT_TOL)
    assert not arm.in_range(beyond)


def test_scene_home_exactly_at_the_limits_is_accepted_and_beyond_refused(arm, tmp_path):
    lim = np.rad2deg(arm.limits.upper)
    at = "[" + ", ".join(f"{x:g}" for x in lim) + "]"
    p = tmp_path / "home.toml"
    p.write_text(BASE.replace("floor_z_mm", f"r1_home_deg = {at}\nfloor_z_mm", 1))
    sc = scene.load(p)
    assert np.allclose(sc.home["r1"], arm.limits.upper, atol=1e-12)
    beyond = lim.copy()
    beyond[3] += 1e-6
    p.write_text(BASE.replace("floor_z_mm", "r1_home_deg = [" + ", ".join(
        f"{x:.7f}" for x in beyond) + "]\nfloor_z_mm", 1))
    with pytest.raises(InputError, match=r"joint 4 = 350 deg is outside its range \[-350, 350\]"):
        scene.load(p)


def test_calibration_joint_exactly_at_its_limit(tmp_path, capsys):
    lines = CAL_CSV.read_text().splitlines()
    header = lines[0].split(",")
    k = header.index("r1_q2_deg")

    def with_q2(value: str) -> Path:
        rows = [ln.split(",") for ln in lines[1:]]
        rows[0][k] = value
        p = tmp_path / f"q2_{value}.csv"
        p.write_text("\n".join([lines[0]] + [",".join(r) for r in rows]) + "\n")
        return p

    assert main(["calibrate", str(with_q2("70")), "--json"]) == 0   # on the limit: a reading
    out = json.loads(capsys.readouterr().out)
    assert out["max_residual_mm"] > 100                              # (a wrong one, it shows)
    assert main(["calibrate", str(with_q2("70.0001")), "--json"]) == 2
    err = capsys.readouterr().err
    assert "Robot1 joint 2 at P1 = 70.0001 deg is outside its range [-120, 70] deg" in err


# --- zero-length seam ------------------------------------------------------------------------

def test_zero_length_seam_is_refused_at_every_level(tmp_path):
    from dualweld_sim.planning.timing import weld_profile
    from dualweld_sim.seams.base import ParametricSeam, resample_arclength

    dot = ParametricSeam("dot", (0.0, 1.0), lambda u: np.zeros((len(u), 3)),
                         lambda u: np.tile([0.0, 0.0, 1.0], (len(u), 1)))
    with pytest.raises(ValueError, match="zero length"):
        resample_arclength(dot, spacing=1e-3)
    with pytest.raises(ValueError, match="must be positive"):
        weld_profile(0.0, 0.016, 1.0, 0.01)
    for d in ("0.0", "1e-9", "-200.0"):
        p = tmp_path / "dot.toml"
        p.write_text(BASE.replace("diameter_mm = 200.0", f"diameter_mm = {d}"))
        with pytest.raises(InputError, match=r"diameter_mm = .* is outside \[1, 10000\]"):
            scene.load(p)


def test_shortest_allowed_seam_is_a_plan_failure_not_a_crash(arm, tmp_path):
    """The smallest pipe a scene may give (1 mm): the seam normal turns 180 deg within ~1.6 mm,
    which the part robot cannot follow at any usable speed. The planner says so (time, place,
    cause) instead of raising."""
    from dualweld_sim.cells.zhang2012.planner import plan_pass

    p = tmp_path / "tiny.toml"
    p.write_text(BASE.replace("diameter_mm = 200.0", "diameter_mm = 1.0")
                 .replace("wall_mm = 8.0", "wall_mm = 0.4").replace("arcs = [1, 2]", "arcs = [1]"))
    sc = scene.load(p)
    assert sc.pipe.diameter == pytest.approx(1e-3)
    plan = plan_pass(sc, arm)
    f = plan.failure
    assert f is not None and f.segment == "weld_arc1" and f.robot == "r2"
    # the same closed-form branch all along: the joints would have to move too fast
    assert f.cause == "joint_speed"
    assert 0.0 < f.time < 1.0 and "s = " in f.detail


# --- collinear calibration points ------------------------------------------------------------

def _line_points(offset_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Four touch points 100 mm apart on a line, the second moved offset_m off it, in R2 and
    (under a fixed T_R1_R2) in R1."""
    p2 = np.array([[1.0, 0.0, -0.4], [1.1, 0.0, -0.4], [1.2, 0.0, -0.4], [1.3, 0.0, -0.4]])
    p2[1, 1] += offset_m
    c, s = np.cos(0.7), np.sin(0.7)
    T = transform(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), np.array([1.7, 1.65, 0.0]))
    return p2 @ T[:3, :3].T + T[:3, 3], p2


def test_collinear_touch_points_are_refused_just_off_the_line_accepted():
    p1, p2 = _line_points(0.0)
    with pytest.raises(InputError, match="collinear touch points in R1"):
        least_squares(p1, p2)
    with pytest.raises(InputError, match="collinear"):
        calibrate(p1, p2)
    p1, p2 = _line_points(0.9 * MIN_LINE_DISTANCE_M * 4 / 3)  # max off-line distance 0.9 mm
    with pytest.raises(InputError, match="collinear"):
        least_squares(p1, p2)
    p1, p2 = _line_points(2.0 * MIN_LINE_DISTANCE_M * 4 / 3)  # 2 mm: determined, exact data
    cal = least_squares(p1, p2)
    assert cal.max_residual_m < 1e-9
    c, s = np.cos(0.7), np.sin(0.7)
    assert np.allclose(cal.T_R1_R2[:3, :3], [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-9)
    assert np.allclose(cal.T_R1_R2[:3, 3], [1.7, 1.65, 0.0], atol=1e-9)


def test_collinear_touch_points_from_joint_angles_exit_2(arm, tmp_path, capsys):
    """Both tool tips moved 0, 50, 100 mm along x at a fixed orientation (IK): `dualweld
    calibrate` refuses the record, naming the problem."""
    tp = load_touch_points(CAL_CSV)
    header = CAL_CSV.read_text().splitlines()[0]
    rows = []
    for k, s in enumerate((0.0, 0.05, 0.1)):
        qs = []
        for q0 in (tp.q_r1[0], tp.q_r2[0]):
            T = arm.fk(q0)
            T[:3, 3] += [s, 0.0, 0.0]
            qs.append(arm.ik(T, q0)[0])
        rows.append(f"L{k}," + ",".join(f"{v:.9f}" for v in np.rad2deg(np.concatenate(qs))))
    p = tmp_path / "line.csv"
    p.write_text(header + "\n" + "\n".join(rows) + "\n")
    assert main(["calibrate", str(p)]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and len(cap.err.splitlines()) == 1
    assert "collinear touch points in R1: all 3 points lie within 0.000 mm of one line" in cap.err


# --- a seam the robots cannot follow ---------------------------------------------------------

def _run(args: list[str], capsys) -> tuple[int, str, str]:
    code = main(args)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_spot_out_of_reach_exits_1_with_time_place_cause(tmp_path, capsys):
    p = tmp_path / "far.toml"
    p.write_text(BASE.replace("spot_mm = [1000.0, 600.0, 300.0]", "spot_mm = [4000.0, 0.0, 300.0]"))
    out = tmp_path / "out"
    code, so, se = _run(["run", str(p), "--out", str(out), "--no-video"], capsys)
    assert code == 1 and "Traceback" not in se
    assert "FAILED at 0.00 s (approach, reach)" in so and "[4000.0, 0.0, 300.0] mm" in so
    rep = json.loads((out / "report.json").read_text())
    assert rep["passed"] is False and rep["failed_checks"] == ["reach"]
    assert rep["failure"] == {"time_s": 0.0, "segment": "approach", "cause": "reach",
                              "robot": "r1", "detail": rep["failure"]["detail"]}
    assert (out / "report.md").read_text().count("**FAIL**") == 1
    assert not list(out.glob(".dualweld-*"))


def test_seam3_fails_at_its_first_bad_sample_and_still_reports(tmp_path, capsys):
    """Seam 3 at seam 2's placement (the bundled seam-3 scene has its own placement now): the
    part robot cannot keep one joint branch along arc 1."""
    out = tmp_path / "out"
    scene_file = tmp_path / "seam3_at_seam2_placement.toml"
    text = BASE.replace("mitre = 2 ", "mitre = 3 ").replace("[-90.0, 0.0, 45.0]",
                                                            "[-90.0, 0.0, 75.0]")
    assert "mitre = 3" in text and "[-90.0, 0.0, 75.0]" in text
    scene_file.write_text(text)
    code, so, se = _run(["run", str(scene_file), "--out", str(out), "--no-video"], capsys)
    assert code == 1 and "Traceback" not in se
    rep = json.loads((out / "report.json").read_text())
    f = rep["failure"]
    assert (f["segment"], f["cause"], f["robot"]) == ("weld_arc1", "branch_jump", "r2")
    assert 5.0 < f["time_s"] < 20.0 and f"FAILED at {f['time_s']:.2f} s" in so
    # the sweep command that would search a placement for it
    assert f"hint: search a placement for it: dualweld sweep --search {scene_file} --out " \
        "search_seam3_at_seam2_placement\n" in so
    assert "s = " in f["detail"] and " mm" in f["detail"]      # the place along the seam
    assert (out / "model.xml").stat().st_size > 10_000
    # the weld as tracked up to the failing sample, and its plots (weld time, as the failure's)
    traj = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert traj[-1, 0] == pytest.approx(f["time_s"] - 0.01, abs=1e-9)
    assert (out / "plots" / "r2_displacement.png").is_file()


def test_a_path_jump_is_put_down_to_its_cause():
    """The planner's failure cause for a jump in the tracked path: the wrist singularity when
    |sin theta5| < 0.05 at the jump, a branch change, else the joint speed."""
    from dualweld_sim.kinematics.branches import TrackResult
    from dualweld_sim.cells.zhang2012.planner import _jump_cause

    q = np.zeros((3, 6))
    q[:, 4] = [0.5, 0.5, 0.5]
    same = TrackResult(q=q, branch=np.array([2, 2, 2]), ok=np.ones(3, bool),
                       max_step=np.array([0.0, 0.0, 1.0]))
    assert _jump_cause(same, 2) == "joint_speed"
    other = TrackResult(q=q, branch=np.array([2, 2, 6]), ok=np.ones(3, bool),
                        max_step=np.array([0.0, 0.0, 1.0]))
    assert _jump_cause(other, 2) == "branch_jump"
    q2 = q.copy()
    q2[1, 4] = 0.01
    wrist = TrackResult(q=q2, branch=np.array([2, 2, 6]), ok=np.ones(3, bool),
                        max_step=np.array([0.0, 0.0, 1.0]))
    assert _jump_cause(wrist, 2) == "singularity"
