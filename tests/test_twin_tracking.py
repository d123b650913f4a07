"""Tracking from the many 2 pi twins of an arm with +-360 deg joints (the UR5e: up to 256 start
configurations per pose): one track per class of twins, shifted (``branches.track_twins``),
agrees with the sample-by-sample rule on every usable track; the planner measures clearance and
probes moves once per configuration in space; the UR5e seam-2 scene with both robots in reach
plans (or fails with its reason) in seconds, not minutes."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from dualweld_sim import robots
from dualweld_sim import transforms as tf
from dualweld_sim.kinematics import branches

ROOT = Path(__file__).resolve().parents[1]


def _ur_path(n: int = 400):
    ur = robots.get("ur5e")
    q0 = np.array([0.3, -1.2, 1.4, -1.6, -1.5, 0.2])
    s = np.linspace(0.0, 1.0, n)
    T = np.repeat(ur.fk(q0)[None], n, axis=0)
    T[:, :3, 3] += s[:, None] * np.array([0.15, 0.1, -0.1])
    T[:, :3, :3] = T[:, :3, :3] @ np.array([tf.rot("z", 2.0 * v) for v in s])
    return ur, q0, T


def test_twin_classes_group_the_256_starts_of_a_ur5e_pose():
    ur, q0, T = _ur_path(2)
    starts = ur.ik(T[0], q_ref=q0)
    rep, shift = branches.twin_classes(starts)
    assert len(starts) > branches.TWIN_TRACKING_ABOVE
    assert len(np.unique(rep)) == 8                       # the 8 closed-form branches
    np.testing.assert_allclose(starts, starts[rep] + shift, atol=1e-12)
    assert np.all(np.abs(shift / (2 * np.pi) - np.rint(shift / (2 * np.pi))) < 1e-12)


def test_twin_tracking_agrees_with_the_rule_on_every_usable_track(monkeypatch):
    """Against ``track_reference`` (the rule sample by sample, every start): a track usable
    there (every sample solved, no joint step above 0.05 rad) is usable here and the same path
    to 1e-12 rad; here usable implies usable there; the rule ran once per class (8)."""
    ur, q0, T = _ur_path()
    starts = ur.ik(T[0], q_ref=q0)
    sol, ok = ur.ik_branches(T, theta4_ref=q0[5])
    calls = []
    one = branches._track_one
    monkeypatch.setattr(branches, "_track_one", lambda *a: calls.append(1) or one(*a))
    mine = ur.track(T, starts)
    assert len(calls) == 8
    ref = branches.track_reference(sol, ok, starts, ur.weights, ur.limits.lower,
                                   ur.limits.upper)

    def usable(r):
        return r.ok.all(axis=1) & (r.max_step.max(axis=1) < 0.05)

    a, b = usable(mine), usable(ref)
    assert b.sum() > 100 and np.array_equal(a, b)
    assert np.abs(mine.q[a] - ref.q[a]).max() < 1e-12


def test_fewer_starts_are_tracked_by_the_rule_itself():
    """Up to TWIN_TRACKING_ABOVE starts (every bounded-range arm here) the rule runs per
    start: bit for bit the reference."""
    ur, q0, T = _ur_path(200)
    starts = ur.ik(T[0], q_ref=q0)[:branches.TWIN_TRACKING_ABOVE]
    sol, ok = ur.ik_branches(T, theta4_ref=q0[5])
    mine = ur.track(T, starts)
    ref = branches.track_reference(sol, ok, starts, ur.weights, ur.limits.lower,
                                   ur.limits.upper)
    assert np.array_equal(mine.q, ref.q) and np.array_equal(mine.ok, ref.ok)


def _ur5e_scene(tmp_path: Path) -> Path:
    """Seam 2 with the UR5e on both sides, both in reach: r2 900 mm in front of r1, facing it,
    the spot between them (base frames given: the calibration record is the Table-1 arms')."""
    text = (ROOT / "scenes" / "zhang2012_seam2.toml").read_text()
    lines = []
    for line in text.splitlines():
        if line.startswith("calibration ="):
            line = 'T_R1_R2_xyz_mm = [900.0, 0.0, 0.0]\nT_R1_R2_rpy_deg = [0.0, 0.0, 180.0]'
        elif line.startswith(("tool1_mm", "tool2_mm")):
            continue
        elif line.startswith("spot_mm"):
            line = "spot_mm = [450.0, 0.0, 100.0]"
        lines.append(line.replace('model = "zhang2012_arm"', 'model = "ur5e"'))
    path = tmp_path / "ur5e_seam2.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_ur5e_seam2_scene_in_reach_plans_in_seconds(tmp_path):
    """Planned as ``dualweld run`` plans it (the cell's MuJoCo model as the clearance probe):
    a plan of both arcs, or a failure naming its robot, segment, cause and time. Before: 256
    starts tracked one by one and every twin's clearance measured, 47-62 s at load 11-18 (the
    planner alone; minutes with the clearance probe)."""
    from dualweld_sim import cells, scene
    from dualweld_sim.pipeline import build_cell_model

    task = scene.load(_ur5e_scene(tmp_path))
    assert [s.name for s in (task.robot1, task.robot2)] == ["ur5e", "ur5e"]
    _, model = build_cell_model(task)
    t = time.process_time()
    plan = cells.get(task.cell).plan(task, model, lambda msg: None)
    cpu = time.process_time() - t
    print(f"UR5e seam-2 plan: {cpu:.2f} s CPU, failure {plan.failure}")
    if plan.failure is None:
        assert {s.name for s in plan.segments} >= {"weld_arc1", "weld_arc2"}
        assert np.all(np.isfinite(plan.q))
    else:
        f = plan.failure
        assert f.robot in ("r1", "r2") and f.cause and f.time >= 0.0 and f.detail
    assert cpu < 20.0
