"""sim/simulate.py: the rollout-based simulation against a plain mj_step loop, and contacts."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dualweld_sim.sim.simulate import (PENETRATION_SENSOR, add_penetration_sensor,
                                       joint_qpos_index, servo_inputs, simulate, stepping_model)

ARM = ["shoulder", "elbow"]


def _two_link_spec(obstacle: bool = True, gap: float = 0.02) -> mujoco.MjSpec:
    """A planar two-link arm (hinges about z, gravity on) and, optionally, a post in its way."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    spec.default.geom.gap = gap
    wb = spec.worldbody
    b1 = wb.add_body(name="link1", pos=[0, 0, 0.1])
    b1.add_joint(name="shoulder", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0], damping=1,
                 armature=0.05)
    b1.add_geom(name="link1", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.03, 0, 0],
                fromto=[0, 0, 0, 0.4, 0, 0])
    b2 = b1.add_body(name="link2", pos=[0.4, 0, 0])
    b2.add_joint(name="elbow", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0], damping=1,
                 armature=0.05)
    b2.add_geom(name="link2", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.025, 0, 0],
                fromto=[0, 0, 0, 0.3, 0, 0])
    if obstacle:  # a post the forearm sweeps through when the shoulder passes about -0.5 rad
        wb.add_geom(name="post", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.04, 0.2, 0.04],
                    pos=[0.45, 0, 0.45])
    spec.add_exclude(bodyname1="link1", bodyname2="link2")
    for j in ARM:
        a = spec.add_actuator(name=j, target=j, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=100, kv=4)
    add_penetration_sensor(spec)
    return spec


def _plan(n: int = 151, dt: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) * dt
    s = np.clip(t / t[-1], 0, 1)
    s = s * s * s * (10 - 15 * s + 6 * s * s)  # quintic 0 -> 1
    q = np.column_stack([-1.2 * s, 0.4 * s])
    return t, q


def _reference(model: mujoco.MjModel, t: np.ndarray, q: np.ndarray):
    """simulate()'s contract as a plain Python loop: the servo inputs of every step, mj_step,
    and a penetration scan of every step's contacts (they belong to the step's start)."""
    qidx = joint_qpos_index(model, ARM)
    d = mujoco.MjData(model)
    d.qpos[qidx] = q[0]
    d.ctrl[:] = q[0]
    mujoco.mj_forward(model, d)
    u = servo_inputs(model, ARM, t, q, ctrl0=d.ctrl.copy())
    qpos = [d.qpos.copy()]
    first: dict[tuple[int, int], float] = {}
    for k in range(len(u.ctrl)):
        d.ctrl[:] = u.ctrl[k]
        d.qfrc_applied[:] = u.qfrc[k]
        t_start = d.time
        mujoco.mj_step(model, d)
        for c in range(d.ncon):
            key = (int(d.contact.geom1[c]), int(d.contact.geom2[c]))
            if d.contact.dist[c] < 0 and key not in first:
                first[key] = t_start
        if (k + 1) % u.sub == 0:
            qpos.append(d.qpos.copy())
    return np.array(qpos), first


def test_simulate_equals_a_plain_step_loop_and_finds_the_first_penetration():
    model = _two_link_spec().compile()
    t, q = _plan()
    res = simulate(model, ARM, t, q)
    ref_qpos, first = _reference(stepping_model(model), t, q)
    assert np.array_equal(res.qpos, ref_qpos)  # the same bits
    assert first, "the plan must drive the forearm through the post"
    names = {(c.geom1, c.geom2): c for c in res.contacts}
    post = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "post")
    for (g1, g2), t0 in first.items():
        ev = names[(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g1),
                    mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g2))]
        assert ev.time == pytest.approx(t0, abs=1e-12) and ev.depth > 0
        assert post in (g1, g2)
    assert len(res.contacts) == len(first)
    assert res.steps == (len(t) - 1) * 5


def test_the_gap_changes_no_bit_of_the_motion():
    t, q = _plan()
    wide = simulate(_two_link_spec(gap=0.05).compile(), ARM, t, q)
    none = simulate(_two_link_spec(gap=0.0).compile(), ARM, t, q)
    assert np.array_equal(wide.qpos, none.qpos) and np.array_equal(wide.qvel, none.qvel)
    assert [c.time for c in wide.contacts] == [c.time for c in none.contacts]


def test_the_collision_filter_drops_pairs_and_a_free_path_has_none():
    model = _two_link_spec().compile()
    t, q = _plan()
    assert simulate(model, ARM, t, q, collision_filter=lambda g1, g2: False).contacts == []
    clear = simulate(_two_link_spec(obstacle=False).compile(), ARM, t, q)
    assert clear.contacts == [] and not clear.warnings


def test_progress_is_reported_per_chunk_up_to_one(monkeypatch):
    import dualweld_sim.sim.simulate as simmod

    monkeypatch.setattr(simmod, "ROLLOUT_SAMPLES", 40)
    model = _two_link_spec().compile()
    t, q = _plan()
    seen: list[float] = []
    chunked = simulate(model, ARM, t, q, progress=seen.append)
    monkeypatch.setattr(simmod, "ROLLOUT_SAMPLES", 10_000)
    whole = simulate(model, ARM, t, q)
    assert seen == pytest.approx([40 / 150, 80 / 150, 120 / 150, 1.0])
    assert np.array_equal(chunked.qpos, whole.qpos)
    assert [(c.geom1, c.geom2, c.time) for c in chunked.contacts] == \
        [(c.geom1, c.geom2, c.time) for c in whole.contacts]


def test_a_model_without_the_sensor_is_refused():
    spec = _two_link_spec()
    spec.delete(spec.sensor(PENETRATION_SENSOR))
    t, q = _plan()
    with pytest.raises(ValueError, match="add_penetration_sensor"):
        simulate(spec.compile(), ARM, t, q)


def test_rollout_calls_are_sized_by_the_clock_to_bound_the_signal_latency(monkeypatch):
    """A rollout call is one C call that no signal handler interrupts: the calls are sized
    to about ROLLOUT_CALL_S of work from the cost measured so far, between 1 and the cap."""
    import dualweld_sim.sim.simulate as simmod

    assert simmod.next_chunk(0, 0.0) == simmod.ROLLOUT_FIRST_SAMPLES
    # 50 samples took 0.5 s (a loaded machine): 10 ms a sample -> 25 samples for 0.25 s
    assert simmod.next_chunk(50, 0.5) == int(simmod.ROLLOUT_CALL_S / 0.01)
    assert simmod.next_chunk(50, 1e-6) == simmod.ROLLOUT_SAMPLES      # capped
    assert simmod.next_chunk(10, 100.0) == 1                           # never zero
    # the clock changes only the chunking, never the result: one sample a call == one call
    model = _two_link_spec().compile()
    t, q = _plan()
    monkeypatch.setattr(simmod, "ROLLOUT_CALL_S", 0.0)
    single = simulate(model, ARM, t, q)
    monkeypatch.setattr(simmod, "ROLLOUT_CALL_S", 1e9)
    whole = simulate(model, ARM, t, q)
    assert np.array_equal(single.qpos, whole.qpos) and np.array_equal(single.qvel, whole.qvel)
