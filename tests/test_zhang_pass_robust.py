"""r2's branch choice in the two-robot pass: the wrist-flip tie and the joint-space moves.

At 1/16 (and 1/2) of seam 2's weld speed the planner used to take, on a 1.3e-14 difference in
weld speed ratio between r2's two wrist-flip start branches, the one whose second arc ends a
full theta6 turn from home; the joint-space return home then swept the pipe 151 mm into r1
(656 s of a 660 s pass). The branches are now chosen as a whole (``cells.zhang2012.planner.choose_tracks``):
speed ratios within RATIO_RTOL tie, and every joint-space move is probed at every sample.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from dualweld_sim import pipeline, robots, scene
from dualweld_sim.checks.geometry import ClearanceProbe
from dualweld_sim.cells.zhang2012 import planner as zp
from dualweld_sim.cells.zhang2012.cell import JOINT_NAMES
from dualweld_sim.sim.simulate import joint_qpos_index

SCENES = Path(__file__).resolve().parents[1] / "scenes"


def _cell(path=None):
    sc = scene.load(path) if path else scene.load()
    arm = robots.get(sc.robot_model)
    _, model = pipeline.build_cell_model(sc)
    return sc, arm, ClearanceProbe(model, joint_qpos_index(model, JOINT_NAMES))


def _moves(plan):
    return [s for s in plan.segments if s.name.startswith(("return", "move"))]


def _seg(plan, name):
    return next(s for s in plan.segments if s.name == name)


def _every_sample(probe, q):
    return min(probe(q[i:i + 1]) for i in range(len(q)))


@pytest.fixture(scope="module")
def seam2():
    sc, arm, probe = _cell()
    return sc, arm, probe, zp.plan_pass(sc, arm, clearance=probe)


def test_seam2_return_moves_keep_the_clearance_at_every_sample(seam2):
    _, _, probe, plan = seam2
    assert plan.failure is None
    clear = {s.name: _every_sample(probe, plan.q[s.i0:s.i1 + 1]) for s in _moves(plan)}
    # r2 unwinds theta6 by a full turn between the arcs (19.5 mm), none left for the way home
    assert clear["return_before_arc2"] == pytest.approx(0.0195, abs=5e-4)
    assert clear["return_home"] == pytest.approx(0.0180, abs=5e-4)
    s = _seg(plan, "return_before_arc2")
    dq = plan.q[s.i1, 6:] - plan.q[s.i0, 6:]
    assert np.rad2deg(np.abs(dq[:5])).max() < 1e-6
    assert abs(np.rad2deg(dq[5])) == pytest.approx(360.0, abs=1e-6)
    # the unwinding, jerk-limited at 100 deg/s, 400 deg/s^2, 8000 deg/s^3: 3.6 + 0.25 + 0.05 =
    # 3.9 s; the quintic's 1.875 * 3.6 = 6.75 s made the pass 60.74 s
    assert s.t1 - s.t0 == pytest.approx(3.90, abs=0.005)
    # the torch's approaches and retracts, 80 mm at 50 mm/s, jerk-limited along their path:
    # 1.6 s + the ramps = 1.67 s each (the quintic's 1.875 * 1.6 = 3.0 s made the pass 57.89 s)
    for name in ("approach_arc1", "retract_arc1", "approach_arc2", "retract_arc2"):
        assert _seg(plan, name).t1 - _seg(plan, name).t0 == pytest.approx(1.67, abs=0.005)
    assert plan.t[-1] == pytest.approx(57.89 - 4 * (3.0 - 1.67), abs=0.005)
    assert not [n for n in plan.notes if "joint-space" in n]
    # r1's branch clears r2 at arc 1's start in one of r2's configurations there: no note
    # (it used to be probed against r2's first IK solution only and always noted a miss)
    assert plan.notes == []


@pytest.mark.parametrize("factor", [1 / 16, 1 / 2, 2])
def test_seam2_at_other_weld_speeds_takes_the_same_branches(seam2, factor):
    """The welded path is the same at any speed: so are the branches, the joint-space moves and
    their clearance; only the weld segments' durations scale."""
    sc, arm, probe, nominal = seam2
    other = dataclasses.replace(sc, weld=dataclasses.replace(sc.weld, speed=sc.weld.speed * factor))
    plan = zp.plan_pass(other, arm, clearance=probe)
    assert plan.failure is None
    assert [s.name for s in plan.segments] == [s.name for s in nominal.segments]
    for s, n in zip(plan.segments, nominal.segments):
        assert np.abs(plan.q[s.i0] - nominal.q[n.i0]).max() < 1e-9, s.name
        assert np.abs(plan.q[s.i1] - nominal.q[n.i1]).max() < 1e-9, s.name
        if not s.welding:
            assert s.t1 - s.t0 == pytest.approx(n.t1 - n.t0, abs=1e-9), s.name
    for s in _moves(plan):
        assert _every_sample(probe, plan.q[s.i0:s.i1 + 1]) >= 0.0175
    # whole pass, every 10th sample: the same 15.7 mm (r2's forearm to the gripper palm)
    assert probe(plan.q[::10]) == pytest.approx(0.01567, abs=2e-4)
    dt = sc.motion.dt
    v = np.abs(np.diff(plan.q, axis=0)) / dt / np.tile(arm.limits.max_speed, 2)
    a = np.abs(np.diff(plan.q, 2, axis=0)) / dt ** 2 / np.tile(sc.motion.max_accel, 2)
    assert v.max() == pytest.approx(0.5, abs=1e-5)     # transitions at half of Table 1's speeds
    # the jerk-limited unwinding uses its whole acceleration (the quintic used 0.15 of it)
    assert 0.99 < a.max() <= 1.0
    w = plan.weld_index >= 0
    v_weld = v[w[1:] & w[:-1]].max()                    # welding: 0.1255 at 16 mm/s
    assert v_weld == pytest.approx(0.1255 * factor, rel=0.02)


def test_wrist_flip_ratios_tie_distinct_ratios_do_not():
    # seam 2 at 1 mm/s: the two wrist-flip start branches' speed ratios as tracked
    r = [0.004373831023916032, 0.00437383102390331, 0.0044, 0.004373831023916032]
    assert zp.ratio_classes(r) == [0, 0, 1, 0]
    assert zp.ratio_classes([0.1, 0.1 * (1 + 2 * zp.RATIO_RTOL)]) == [0, 1]


def _opt(q0, q1, ratio=0.1, margin=0.2, blocked=False):
    q = np.zeros((2, 6))
    q[0, 5], q[1, 5] = q0, q1
    return zp.TrackOption(q, blocked, ratio, margin)


def _options():
    """Two arcs, joint 6 only (rad), home = arc 1's start. Arc 1: A and its tie B (speed
    ratio 1e-13 higher), C slower (0.2). A -> a2 needs no move between the arcs but 3.5 home;
    B -> b2 moves 2 between and 2 home; C -> c2 does not move at all."""
    arc1 = [_opt(0.0, -1.0), _opt(10.0, 9.0, ratio=0.1 * (1 + 1e-13)), _opt(20.0, 20.0, 0.2)]
    arc2 = [_opt(-1.0, -3.5), _opt(11.0, 12.0), _opt(20.0, 20.0)]
    return [arc1, arc2]


def _short(kind, a, b):
    """Accept a move of less than 3 rad (a stand-in for the clearance probe)."""
    return float(np.abs(b - a).max()) < 3.0


def test_choose_tracks_prefers_the_tied_branch_whose_moves_keep_the_clearance():
    w = np.ones(6)
    free = zp.choose_tracks(_options(), w, None, None)    # no probe: the least motion (3.5)
    assert free.index == [0, 0] and free.moves_clear and free.probed == 0
    asked = []

    def short(kind, a, b):
        asked.append((kind, float(np.abs(b - a).max())))
        return _short(kind, a, b)

    got = zp.choose_tracks(_options(), w, None, short)
    assert got.index == [1, 1] and got.moves_clear       # B: 2 + 2 rad, both accepted
    assert asked == [("between", 2.0), ("home", 3.5), ("home", 2.0)] and got.probed == 3
    # a weld track below the clearance loses before any move is looked at
    opts = _options()
    opts[0][1] = dataclasses.replace(opts[0][1], blocked=True)
    assert zp.choose_tracks(opts, w, None, short).index == [2, 2]
    # every move refused: the slower C, which needs none, beats the tie
    got = zp.choose_tracks(_options(), w, None, lambda kind, a, b: False)
    assert got.index == [2, 2] and got.moves_clear and got.probed == 6
    # a given home (11 rad): the move to the start is counted and probed too
    home = np.zeros(6)
    home[5] = 11.0
    asked.clear()
    got = zp.choose_tracks(_options(), w, home, short)
    assert got.index == [1, 1] and got.moves_clear       # B: 1 to the start, 2, 1 home
    assert ("start", 1.0) in asked and ("home", 1.0) in asked


def test_choose_tracks_falls_back_to_the_least_motion_when_no_move_is_accepted():
    w = np.ones(6)
    opts = [o[:2] for o in _options()]                    # without C
    got = zp.choose_tracks(opts, w, None, lambda kind, a, b: False)
    assert got.index == [0, 0] and not got.moves_clear and got.probed == 4  # every move
    got = zp.choose_tracks(opts, w, None, _short, budget=1)
    assert got.index == [0, 0] and not got.moves_clear and got.probed == 1


def test_a_nudged_seam1_placement_no_longer_returns_through_the_torch():
    """Seam 1 with the spot 16.82 / 7.53 / 7.54 mm off, travel yaw +2.28 deg, torch roll
    +0.70 deg: the old choice returned home a full theta6 turn, the torch neck 24 mm into
    section 1 at 57.4 s. Now the turn is made between the arcs, clear by 24 mm."""
    sc, arm, probe = _cell(SCENES / "zhang2012_seam1.toml")
    w = sc.weld
    nudged = dataclasses.replace(sc, weld=dataclasses.replace(
        w, spot=w.spot + np.array([16.82, 7.53, 7.54]) * 1e-3,
        travel_yaw=w.travel_yaw + np.deg2rad(2.28), torch_roll=w.torch_roll + np.deg2rad(0.70)))
    plan = zp.plan_pass(nudged, arm, clearance=probe)
    assert plan.failure is None
    clear = {s.name: _every_sample(probe, plan.q[s.i0:s.i1 + 1]) for s in _moves(plan)}
    assert clear["return_before_arc2"] == pytest.approx(0.0241, abs=5e-4)
    assert clear["return_home"] == pytest.approx(0.0183, abs=5e-4)
    assert probe(plan.q[::4]) >= 0.016


def test_choose_tracks_takes_a_move_only_the_alternative_clears_after_the_plain_search():
    w = np.ones(6)
    opts = [o[:2] for o in _options()]                    # without C
    alt_asked = []

    def alt(kind, a, b):
        alt_asked.append(kind)
        return True

    # plain moves clear (B): the alternative is never asked, the choice is as without it
    got = zp.choose_tracks(opts, w, None, _short, alt_ok=alt)
    assert got.index == [1, 1] and got.moves_clear and not got.alt and not alt_asked
    # no plain move clears: the least motion whose moves the alternative accepts (A)
    got = zp.choose_tracks(opts, w, None, lambda kind, a, b: False, alt_ok=alt)
    assert got.index == [0, 0] and got.moves_clear and got.alt
    assert alt_asked == ["between", "home"]               # B's move between (2), A's home (3.5)
    assert got.probed == 4 + 2                             # the plain answers are reused
    got = zp.choose_tracks(opts, w, None, lambda kind, a, b: False,
                           alt_ok=lambda kind, a, b: False)
    assert got.index == [0, 0] and not got.moves_clear and not got.alt


def test_a_nudged_seam3_placement_returns_home_with_r1_turned_away():
    """Seam 3 with the spot (-3.91, 4.82, -2.39) mm off, travel yaw +1.916 deg, torch roll
    -0.4 deg: every branch combination's return home is a full theta4 turn of r2 that took the
    pipe's end extension 7.5 mm through r1's forearm (the run failed: collisions). Now r1 turns
    30 deg about its base while r2 makes that move, then comes back: clear by 16.5 mm."""
    sc, arm, probe = _cell(SCENES / "zhang2012_seam3.toml")
    w = sc.weld
    nudged = dataclasses.replace(sc, weld=dataclasses.replace(
        w, spot=w.spot + np.array([-3.91, 4.82, -2.39]) * 1e-3,
        travel_yaw=w.travel_yaw + np.deg2rad(1.916), torch_roll=w.torch_roll + np.deg2rad(-0.4)))
    plan = zp.plan_pass(nudged, arm, clearance=probe)
    assert plan.failure is None
    assert not [n for n in plan.notes if "no choice" in n]
    assert [n for n in plan.notes if "out of the way" in n]
    names = [s.name for s in plan.segments]
    assert names[-3:] == ["r1_retreat_home", "return_home", "r1_return_home"]
    assert "r1_retreat_before_arc2" not in names
    limit = sc.limits.min_clearance + zp.MOVE_CLEARANCE_RESERVE
    dt = sc.motion.dt
    for s in plan.segments:
        if s.name.startswith(("return", "move", "r1_")):
            q = plan.q[s.i0:s.i1 + 1]
            assert _every_sample(probe, q) > limit, s.name
    assert _every_sample(probe, plan.q[_seg(plan, "return_home").i0:]) == \
        pytest.approx(0.01649, abs=2e-4)
    assert probe(plan.q[::4]) == pytest.approx(0.01567, abs=2e-4)
    for n, turn in (("r1_retreat_home", 30.0), ("r1_return_home", -30.0)):
        s = _seg(plan, n)
        dq = np.rad2deg(plan.q[s.i1] - plan.q[s.i0])
        assert dq[0] == pytest.approx(turn, abs=1e-9)       # r1's base joint only
        assert np.abs(dq[1:]).max() < 1e-9                   # r2 holds still
        # jerk-limited at 45 deg/s, 180 deg/s^2, 3600 deg/s^3: 30/45 + 0.25 + 0.05 = 0.967 s,
        # 0.97 s on the grid (the quintic took 1.875 * 30 / 45 = 1.25 s)
        assert s.t1 - s.t0 == pytest.approx(0.97, abs=1e-9)
        q = plan.q[s.i0:s.i1 + 1]
        v = np.diff(q, axis=0) / dt
        a = np.diff(q, 2, axis=0) / dt ** 2
        j1 = sc.motion.max_jerk[0]
        # at rest at both ends: s = j t^3 / 6 from rest, so the first step reads at most
        # j dt^2 / 6 (1.05e-3 rad/s) and the first second difference j dt (0.63 rad/s^2)
        assert np.abs(v[[0, -1]]).max() <= j1 * dt ** 2 / 6 * (1 + 1e-6)
        assert np.abs(a[[0, -1]]).max() <= j1 * dt * (1 + 1e-6)
    s = _seg(plan, "return_home")
    dq = np.rad2deg(plan.q[s.i1] - plan.q[s.i0])
    assert np.abs(dq[:6]).max() < 1e-9 and abs(dq[9]) == pytest.approx(360.0, abs=1e-6)
    # r2's theta4 turn jerk-limited: 360/55 + 0.25 + 0.05 = 6.85 s (quintic 12.27 s), r1's
    # turns 0.97 s each (1.25 s): 68.77 s with quintics
    assert s.t1 - s.t0 == pytest.approx(6.85, abs=0.005)
    # the torch's approaches and retracts jerk-limited along their path, 80 mm at 50 mm/s:
    # 1.6 s + the ramps each (the quintic's 3.0 s each made the pass 62.78 s)
    lifts = [_seg(plan, f"{m}_arc{k}") for m in ("approach", "retract") for k in (1, 2)]
    assert all(1.6 < g.t1 - g.t0 < 1.7 for g in lifts)
    assert plan.t[-1] == pytest.approx(62.78 - sum(3.0 - (g.t1 - g.t0) for g in lifts),
                                       abs=0.005)
    v = np.abs(np.diff(plan.q, axis=0)) / dt / np.tile(arm.limits.max_speed, 2)
    a = np.abs(np.diff(plan.q, 2, axis=0)) / dt ** 2 / np.tile(sc.motion.max_accel, 2)
    # 6.845 s stretched to 6.85 s on the grid: the turn peaks 0.07 % below half speed
    assert v.max() == pytest.approx(0.5, abs=1e-3) and v.max() <= 0.5 and a.max() <= 1.0
