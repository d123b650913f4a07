"""Run a planned joint trajectory through MuJoCo: position servos plus computed-torque feed-forward.

Each actuated joint has a ``<position>`` actuator whose set-point is the planned joint angle;
as a real controller would, we add the inverse-dynamics torque of the planned motion
(``mj_inverse``: gravity, Coriolis, inertia) minus what the servo itself gives on the plan, via
``qfrc_applied``. The servo then only corrects the residual error.
"""
from __future__ import annotations

import copy
import logging
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Callable

import mujoco
import numpy as np
from mujoco import rollout
from scipy.interpolate import CubicSpline

from ..checks.geometry import geom_label

log = logging.getLogger(__name__)

#: name of the contact sensor simulate() reads (see add_penetration_sensor)
PENETRATION_SENSOR = "penetration"

#: MuJoCo warnings that make a simulation untrustworthy (mjtWarning names)
WARNINGS = {k: int(v) for k, v in mujoco.mjtWarning.__members__.items() if k != "mjNWARNING"}


@dataclass(frozen=True)
class ContactEvent:
    """A penetrating contact seen during simulation: geom names, time (s), depth (m, > 0)."""

    geom1: str
    geom2: str
    time: float
    depth: float


@dataclass
class SimResult:
    """Recorded simulation at the plan's sample times: qpos, qvel (N, nq) (hinge joints: rad)."""

    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    contacts: list[ContactEvent] = field(default_factory=list)
    warnings: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0
    steps: int = 0


def joint_qpos_index(model: mujoco.MjModel, names: list[str]) -> np.ndarray:
    """qpos addresses of the named hinge joints."""
    idx = []
    for n in names:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)
        if j < 0:
            raise KeyError(f"joint {n!r} not in the model")
        idx.append(model.jnt_qposadr[j])
    return np.asarray(idx)


def actuator_index(model: mujoco.MjModel, joint_names: list[str]) -> np.ndarray:
    """Index of the actuator driving each named joint."""
    out = []
    for n in joint_names:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)
        a = np.flatnonzero((model.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT)
                           & (model.actuator_trnid[:, 0] == j))
        if len(a) != 1:
            raise KeyError(f"joint {n!r} needs exactly one actuator, has {len(a)}")
        out.append(a[0])
    return np.asarray(out)


def velocity_lead(model: mujoco.MjModel, aidx: np.ndarray) -> np.ndarray:
    """kv / kp (s) of each position actuator: ``ctrl = q_d + lead * qdot_d`` turns MuJoCo's
    ``kp (ctrl - q) - kv qdot`` into a servo drive's ``kp (q_d - q) + kv (qdot_d - qdot)``, so
    the damping acts on the tracking error and does not load (or saturate) the actuator."""
    kp = -model.actuator_biasprm[aidx, 1]
    kv = -model.actuator_biasprm[aidx, 2]
    return np.where(kp > 0, kv / np.where(kp > 0, kp, 1.0), 0.0)


#: feed-forward samples per thread below which one thread does all (mj_inverse drops the GIL)
FF_SAMPLES_PER_THREAD = 1500


def feedforward(model: mujoco.MjModel, qidx: np.ndarray, aidx: np.ndarray, q: np.ndarray,
                qd: np.ndarray, qdd: np.ndarray, nthread: int | None = None) -> np.ndarray:
    """Applied generalised forces (N, nv) that, with the servos at
    ``ctrl = q + velocity_lead * qd``, realise the plan (rigid-body dynamics, contacts off).

    Samples are independent: long plans are split over ``nthread`` threads (default: the CPU
    count, at most 4, and only with FF_SAMPLES_PER_THREAD samples each), each with its own
    MjData; MuJoCo releases the GIL, and the result is the same as in one thread.
    """
    lead = velocity_lead(model, aidx)
    q, qd, qdd = (np.asarray(a, dtype=float) for a in (q, qd, qdd))
    # the drives' feed-forward models the arms, not contacts (and skips collision detection)
    model = copy.copy(model)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    out = np.zeros((len(q), model.nv))
    dof = model.jnt_dofadr[model.actuator_trnid[aidx, 0]]

    def chunk(i0: int, i1: int) -> None:
        d = mujoco.MjData(model)
        qpos, qvel, qacc, ctrl = _setter(d.qpos, qidx), _setter(d.qvel, dof), \
            _setter(d.qacc, dof), _setter(d.ctrl, aidx)
        qfrc_inverse, qfrc_actuator = d.qfrc_inverse, d.qfrc_actuator
        inverse, fwd_actuation = mujoco.mj_inverse, mujoco.mj_fwdActuation
        for i in range(i0, i1):
            qpos(q[i])
            qvel(qd[i])
            qacc(qdd[i])
            ctrl(q[i] + lead * qd[i])
            inverse(model, d)
            fwd_actuation(model, d)
            np.subtract(qfrc_inverse, qfrc_actuator, out=out[i])

    if nthread is None:
        from ..threads import max_threads

        nthread = min(max_threads(os.cpu_count() or 1), 4,
                      max(1, len(q) // FF_SAMPLES_PER_THREAD))
    if nthread <= 1:
        chunk(0, len(q))
        return out
    edges = np.linspace(0, len(q), nthread + 1).astype(int)
    with ThreadPoolExecutor(max_workers=nthread) as pool:
        for f in [pool.submit(chunk, int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]:
            f.result()
    return out


def _setter(arr: np.ndarray, idx: np.ndarray) -> Callable[[np.ndarray], None]:
    """A fast ``arr[idx] = v``: a slice assignment when idx is a contiguous range."""
    idx = np.asarray(idx)
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        view = arr[int(idx[0]):int(idx[0]) + len(idx)]
        return lambda v: np.copyto(view, v)
    return lambda v: arr.__setitem__(idx, v)


def _record_contacts(model: mujoco.MjModel, d: mujoco.MjData,
                     collision_filter: Callable[[int, int], bool] | None,
                     seen: set[tuple[int, int]], contacts: list[ContactEvent]) -> None:
    """Append the first penetration of every geom pair not seen before (in contact order)."""
    dist = d.contact.dist[: d.ncon]
    for c in np.flatnonzero(dist < 0.0):
        g1, g2 = int(d.contact.geom1[c]), int(d.contact.geom2[c])
        if collision_filter is not None and not collision_filter(g1, g2):
            continue
        if (g1, g2) not in seen:
            seen.add((g1, g2))
            contacts.append(ContactEvent(geom_label(model, g1), geom_label(model, g2),
                                         float(d.time), float(-dist[c])))


def add_penetration_sensor(spec: mujoco.MjSpec) -> None:
    """Add the contact sensor :func:`simulate` reads: over all contacts, how many there are and
    the smallest distance (m; negative = penetration), evaluated at every step."""
    s = spec.add_sensor(name=PENETRATION_SENSOR, type=mujoco.mjtSensor.mjSENS_CONTACT)
    found = 1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND)
    dist = 1 << int(mujoco.mjtConDataField.mjCONDATA_DIST)
    s.intprm[:3] = [found | dist, 1, 1]  # data="found dist" reduce="mindist" num="1"


def stepping_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``model`` for stepping: every geom's gap set to 0.

    A gap only widens the band in which MuJoCo reports contacts that never enter the solver
    (the checks read that band for clearances), so the copy steps to the same bits while
    collision detection skips the near misses (about 2x faster in the two-robot cell)."""
    m = copy.copy(model)
    m.geom_gap[:] = 0.0
    return m


@dataclass(frozen=True)
class ServoInputs:
    """What the controller applies at every MuJoCo step of a plan.

    Attributes:
        ts: (S + 1,) step times (s); step k runs from ts[k] to ts[k + 1].
        ctrl: (S, nu) actuator controls of step k (planned joints: rad, set-point + lead).
        qfrc: (S, nv) applied generalised forces of step k (N m for hinges).
        sub: MuJoCo steps per plan sample.
    """

    ts: np.ndarray
    ctrl: np.ndarray
    qfrc: np.ndarray
    sub: int


def servo_inputs(model: mujoco.MjModel, joint_names: list[str], t_plan: np.ndarray,
                 q_plan: np.ndarray, ctrl0: np.ndarray | None = None) -> ServoInputs:
    """Per-step servo set-points and feed-forward of a plan (see the module docstring).

    ``q_plan`` (N, len(joint_names)) rad at ``t_plan`` (N,) s, uniformly spaced by a whole
    number of MuJoCo time steps; ``ctrl0`` (nu,) holds the actuators not planned (default 0).
    Step k takes the set-point and feed-forward of its start, ``ts[k]``.
    """
    t_plan = np.asarray(t_plan, dtype=float)
    q_plan = np.asarray(q_plan, dtype=float)
    dt_plan = float(t_plan[1] - t_plan[0]) if len(t_plan) > 1 else model.opt.timestep
    sub = int(round(dt_plan / model.opt.timestep))
    if len(t_plan) > 1 and (sub < 1 or abs(sub * model.opt.timestep - dt_plan) > 1e-9):
        raise ValueError(f"plan step {dt_plan} s is not a multiple of the timestep "
                         f"{model.opt.timestep} s")
    qidx = joint_qpos_index(model, joint_names)
    aidx = actuator_index(model, joint_names)
    n_steps = (len(t_plan) - 1) * sub
    ts = np.arange(n_steps + 1) * model.opt.timestep + t_plan[0]
    ctrl = np.zeros((n_steps, model.nu)) if ctrl0 is None else np.tile(ctrl0, (n_steps, 1))
    if n_steps == 0:
        return ServoInputs(ts=ts, ctrl=ctrl, qfrc=np.zeros((0, model.nv)), sub=sub)
    spline = CubicSpline(t_plan, q_plan, axis=0, bc_type="clamped")
    # servo set-points with the velocity lead (see velocity_lead); a set-point one step ahead
    # of the step's start would add kp qdot dt, 0.1 deg of lag on a fast wrist
    ctrl[:, aidx] = spline(ts[:-1]) + velocity_lead(model, aidx) * spline(ts[:-1], 1)
    # feed-forward at plan rate, linearly interpolated between plan samples
    ff_plan = feedforward(model, qidx, aidx, q_plan, spline(t_plan, 1), spline(t_plan, 2))
    qfrc = np.empty((n_steps, model.nv))
    for k in range(model.nv):
        qfrc[:, k] = np.interp(ts[:-1], t_plan, ff_plan[:, k])
    return ServoInputs(ts=ts, ctrl=ctrl, qfrc=qfrc, sub=sub)


#: at most this many plan samples per rollout call (between progress reports)
ROLLOUT_SAMPLES = 5000
#: plan samples of the first rollout call, which measures the cost of a sample
ROLLOUT_FIRST_SAMPLES = 50
#: wall time (s) aimed at per rollout call: a signal's handler runs only between two calls (a
#: rollout is one long C call), so this bounds the SIGTERM/SIGINT latency of a simulation
ROLLOUT_CALL_S = 0.25


def next_chunk(done_samples: int, elapsed_s: float) -> int:
    """Plan samples for the next rollout call, from the wall time the calls so far took:
    about ``ROLLOUT_CALL_S`` of work, at least 1 and at most ``ROLLOUT_SAMPLES``. Results do not
    depend on the chunking (the state and warm start carry over exactly), so sizing the calls
    by the clock keeps the outputs deterministic."""
    if done_samples <= 0:
        return max(1, min(ROLLOUT_FIRST_SAMPLES, ROLLOUT_SAMPLES))
    per_sample = max(elapsed_s, 1e-9) / done_samples
    return int(max(1, min(ROLLOUT_SAMPLES, ROLLOUT_CALL_S / per_sample)))


def simulate(model: mujoco.MjModel, joint_names: list[str], t_plan: np.ndarray,
             q_plan: np.ndarray, progress: Callable[[float], None] | None = None,
             collision_filter: Callable[[int, int], bool] | None = None) -> SimResult:
    """Simulate the whole plan; record at the plan's sample times.

    ``q_plan`` (N, len(joint_names)) rad at ``t_plan`` (N,) s, uniformly spaced by a whole
    number of MuJoCo time steps. ``collision_filter(g1, g2)`` says whether a penetrating
    contact between two geoms counts as a collision (default: all do). The model needs the
    sensor of :func:`add_penetration_sensor`; the open-loop servo inputs are stepped by
    ``mujoco.rollout`` on :func:`stepping_model`, and the steps whose sensor shows a
    penetration are re-examined for the geom pairs.
    """
    wall0 = time.perf_counter()
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, PENETRATION_SENSOR)
    if sid < 0 or model.sensor_type[sid] != mujoco.mjtSensor.mjSENS_CONTACT:
        raise ValueError(f"the model has no contact sensor {PENETRATION_SENSOR!r}: build it "
                         "with sim.simulate.add_penetration_sensor(spec)")
    sadr = int(model.sensor_adr[sid])
    qidx = joint_qpos_index(model, joint_names)
    aidx = actuator_index(model, joint_names)
    m = stepping_model(model)
    d = mujoco.MjData(m)
    d.qpos[qidx] = q_plan[0]
    d.ctrl[aidx] = q_plan[0]
    mujoco.mj_forward(m, d)
    u = servo_inputs(m, joint_names, t_plan, q_plan, ctrl0=d.ctrl.copy())
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, full))
    mujoco.mj_getState(m, d, state, full)
    iq = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME)  # FULLPHYSICS: time, qpos, qvel..
    N = len(t_plan)
    qpos = np.empty((N, model.nq))
    qvel = np.empty((N, model.nv))
    qpos[0], qvel[0] = d.qpos, d.qvel
    contacts: list[ContactEvent] = []
    seen: set[tuple[int, int]] = set()
    spec = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED
    controls = np.concatenate([u.ctrl, u.qfrc], axis=1)
    scratch = mujoco.MjData(m)
    i0, roll_s = 0, 0.0
    while i0 < N - 1:
        i1 = min(i0 + next_chunk(i0, roll_s), N - 1)
        call0 = time.perf_counter()
        k0, k1 = i0 * u.sub, i1 * u.sub
        states, sens = rollout.rollout(m, d, state[None], controls[None, k0:k1],
                                       control_spec=spec,
                                       initial_warmstart=d.qacc_warmstart.copy()[None])
        states, sens = states[0], sens[0]
        rec = states[u.sub - 1::u.sub]  # the states at plan samples i0 + 1 .. i1
        qpos[i0 + 1:i1 + 1] = rec[:, iq:iq + model.nq]
        qvel[i0 + 1:i1 + 1] = rec[:, iq + model.nq:iq + model.nq + model.nv]
        # sensordata of step k is evaluated in the state the step starts from
        hit = np.flatnonzero((sens[:, sadr] > 0) & (sens[:, sadr + 1] < 0.0))
        for j in hit:
            before = state if j == 0 else states[j - 1]
            mujoco.mj_setState(m, scratch, before, full)
            mujoco.mj_kinematics(m, scratch)
            mujoco.mj_collision(m, scratch)
            _record_contacts(model, scratch, collision_filter, seen, contacts)
        state = states[-1].copy()
        roll_s += time.perf_counter() - call0
        i0 = i1
        if progress is not None:
            progress(i1 / (N - 1))
    warnings = {name: int(d.warning[i].number) for name, i in WARNINGS.items()
                if d.warning[i].number}
    if warnings:
        log.warning("MuJoCo warnings during simulation: %s", warnings)
    return SimResult(t=np.asarray(t_plan, dtype=float), qpos=qpos, qvel=qvel, contacts=contacts,
                     warnings=warnings, wall_s=time.perf_counter() - wall0,
                     steps=len(u.ctrl))
