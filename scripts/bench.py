"""Benchmarks against peers and the physical limit (not tests: nothing here is asserted on time).

    python scripts/bench.py [--json] [--quick] [--only CASE[,CASE...]]

Every case runs after a warm-up over repeated runs and reports median / min / max; every figure
is also given as a ratio against a baseline measured in the same run, so it holds on a noisy
machine. Cases (``--only`` names): ``ik`` (closed-form IK, all solutions, and FK, batches of
10k poses; peer: roboticstoolbox-python 1.5), ``ik_arms`` (the batched IK of each closed-form
solver -- spherical, spherical with a reversed joint 3, UR offset wrist, OPW -- per pose, against
the same arm's FK and the Table-1 IK), ``clik`` (the helix of My et al.; baselines: the
paper's eq. (13) at 1 kHz and mink), ``seam2`` (the seam-2 run without video and its parts;
baselines: bare MuJoCo loops), ``program`` (export plus check of the seam-2 robot program,
against the run's plan + simulate + check), ``render`` (frames/s against a bare ``mujoco.Renderer`` loop, and
the whole MP4 unless ``--quick``), ``scaling`` (time against path samples and seams), ``sweep``
(16 seam-2 cases of ``dualweld sweep`` on 1 and 2 LocalCluster workers: speed-up and overhead
per case).

The peers are benchmark-only installs, never dependencies of the package:

    python3 -m venv /work/benchvenv
    /work/benchvenv/bin/pip install -e . 'roboticstoolbox-python[ik]' mink

Without them the peer ratios are null and ``*_peer_error`` says why. Results, the machine and
the command: docs/benchmarks.md.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from dualweld_sim import robots  # noqa: E402
from dualweld_sim.cells.zhang2012.cell import JOINT_NAMES  # noqa: E402

N_POSES = 10_000


def timeit(fn, repeat: int = 7, warmup: int = 1) -> dict:
    """Run fn warmup times, then repeat times; wall-clock seconds (median, min, max)."""
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(ts), "min_s": min(ts), "max_s": max(ts),
            "runs": repeat}


def paired(fa, fb, repeat: int = 3, warmup: int = 1) -> tuple[dict, dict]:
    """Time two functions in alternation (a, b, a, b, ...), so that a change of machine load
    during the run hits both: the ratio of the medians is the figure to read."""
    for _ in range(warmup):
        fa()
        fb()
    ta, tb = [], []
    for _ in range(repeat):
        for f, ts in ((fa, ta), (fb, tb)):
            t0 = time.perf_counter()
            f()
            ts.append(time.perf_counter() - t0)

    def st(ts):
        return {"median_s": statistics.median(ts), "min_s": min(ts), "max_s": max(ts),
                "runs": repeat}

    return st(ta), st(tb)


def _err(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


# ---------------------------------------------------------------------------------------------
# IK and FK against roboticstoolbox-python
# ---------------------------------------------------------------------------------------------
def _rtb_arm(arm):
    """The Table-1 arm as a standard-DH rtb DHRobot.

    Table 1 is modified DH: T = prod Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i). Since
    Rx and Tx commute, regrouping gives standard-DH links Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)
    with a_i, alpha_i taken from the next modified row (0 for the last) and the base
    Rx(alpha_0) Tx(a_0) = identity: the same flange frame.
    """
    import roboticstoolbox as rtb

    rows = arm.chain.rows
    links = []
    for i, r in enumerate(rows):
        nxt = rows[i + 1] if i + 1 < len(rows) else None
        links.append(rtb.RevoluteDH(d=r.d, a=nxt.a if nxt else 0.0,
                                    alpha=nxt.alpha if nxt else 0.0, offset=r.theta_offset,
                                    qlim=[arm.limits.lower[i], arm.limits.upper[i]]))
    assert abs(rows[0].a) < 1e-15 and abs(rows[0].alpha) < 1e-15
    return rtb.DHRobot(links, name="zhang2012_sdh")


def bench_ik_fk(n: int = N_POSES, peer_poses: int = 300) -> dict:
    arm = robots.get("zhang2012_arm")
    rng = np.random.default_rng(0)
    q = rng.uniform(arm.limits.lower, arm.limits.upper, size=(n, 6))
    T = arm.fk(q)
    out: dict = {"poses": n}
    r = timeit(lambda: arm.ik_branches(T), repeat=9)
    out["ik_all_branches"] = r
    out["ik_us_per_pose"] = r["median_s"] / n * 1e6
    r = timeit(lambda: arm.fk(q), repeat=9)
    out["fk"] = r
    out["fk_us_per_pose"] = r["median_s"] / n * 1e6
    # our solutions reach the poses (every reachable branch)
    qs, reach = arm.ik_branches(T[:1000])
    err = np.abs(arm.fk(qs[reach]) - np.repeat(T[:1000, None], 8, axis=1)[reach]).max()
    out["ik_max_fk_residual_m"] = float(err)
    out["ik_solutions_per_pose"] = float(reach.sum(axis=1).mean())
    for key in ("ik_speedup_vs_peer", "fk_speedup_vs_peer", "peer_ik_us_per_pose",
                "peer_fk_us_per_pose"):
        out[key] = None
    try:
        peer = _rtb_arm(arm)
        # the peer's FK must agree with ours before anything is timed
        Tp = np.asarray(peer.fkine(q[:200]).A)
        fk_gap = float(np.abs(Tp - T[:200]).max())
        assert fk_gap < 1e-9, f"rtb standard-DH model disagrees with our FK by {fk_gap} m"
        out["peer_fk_agreement_m"] = fk_gap
        r = timeit(lambda: peer.fkine(q), repeat=3)
        out["peer_fk"] = r
        out["peer_fk_us_per_pose"] = r["median_s"] / n * 1e6
        out["fk_speedup_vs_peer"] = out["peer_fk_us_per_pose"] / out["fk_us_per_pose"]
    except Exception as exc:  # the peer is optional; say why it is missing
        out["fk_peer_error"] = _err(exc)
    try:
        peer = _rtb_arm(arm)
        t0 = time.perf_counter()
        solver = peer.analytic_ik()  # derived symbolically once per robot
        out["peer_ik_derivation_s"] = time.perf_counter() - t0
        m = peer_poses
        poses = [T[i] for i in range(m)]
        sols = [solver.solve(P, joint_limits=False) for P in poses[:50]]
        # agreement: the peer's solutions reach the pose and are the same set as ours
        ours, ok = arm.ik_branches(T[:50])
        worst, same = 0.0, 0
        for i, s in enumerate(sols):
            qp = np.atleast_2d(np.asarray(s.q))
            if qp.size:
                worst = max(worst, float(np.abs(arm.fk(qp) - T[i]).max()))
            mine = ours[i][ok[i]]
            d = np.abs(np.angle(np.exp(1j * (qp[:, None, :] - mine[None, :, :]))))
            same += int(len(qp) == len(mine) and np.all(d.max(axis=-1).min(axis=1) < 1e-6))
        out["peer_ik_max_fk_residual_m"] = worst
        out["peer_ik_same_solution_set"] = f"{same}/{len(sols)} poses"

        def peer_ik():
            for P in poses:
                solver.solve(P, joint_limits=False)

        r = timeit(peer_ik, repeat=5)
        out["peer_ik"] = r
        out["peer_ik_poses"] = m
        out["peer_ik_us_per_pose"] = r["median_s"] / m * 1e6
        out["ik_speedup_vs_peer"] = out["peer_ik_us_per_pose"] / out["ik_us_per_pose"]
    except Exception as exc:
        out["ik_peer_error"] = _err(exc)
    return out


# ---------------------------------------------------------------------------------------------
# Batched closed-form IK of every solver kind, against the same arm's FK and the Table-1 IK
# ---------------------------------------------------------------------------------------------
def _ik_arms() -> dict:
    """One arm per closed-form path: the Table-1 arm (spherical), the same with joint 3 reversed
    (DH sign -1, the Fanuc / Motoman case), the UR5e (offset wrist) and the KR6 R700 sixx given
    by its OPW parameters (OPW's own IK)."""
    from dualweld_sim.kinematics.dh import DHChain

    t1 = robots.get("zhang2012_arm")
    rows = list(t1.chain.rows)
    rows[2] = dataclasses.replace(rows[2], sign=-1.0)
    flipped = dataclasses.replace(t1, name="zhang2012_arm_j3_reversed",
                                  chain=DHChain(rows=tuple(rows), convention=t1.chain.convention))
    return {"zhang2012_arm": t1, "j3_reversed": flipped, "ur5e": robots.get("ur5e"),
            "kuka_kr6_r700_sixx_opw": robots.get("kuka_kr6_r700_sixx_opw")}


def bench_ik_arms(quick: bool, n: int = N_POSES) -> dict:
    """Per arm: all-branch IK of n poses (us per pose), the same arm's FK of the same joints
    (the baseline, timed in alternation with it: ``ik_vs_fk``), and the ratio to the Table-1
    arm's IK timed in alternation too (``ik_vs_table1_ik``); target <= 3 us per pose."""
    arms = _ik_arms()
    base = arms["zhang2012_arm"]
    rng = np.random.default_rng(0)
    repeat = 3 if quick else 7
    out: dict = {"poses": n, "target_us_per_pose": 3.0}
    qb = rng.uniform(base.limits.lower, base.limits.upper, size=(n, 6))
    Tb = base.fk(qb)
    for name, arm in arms.items():
        q = rng.uniform(arm.limits.lower, arm.limits.upper, size=(n, 6))
        T = arm.fk(q)
        r_ik, r_fk = paired(lambda: arm.ik_branches(T), lambda: arm.fk(q), repeat=repeat)
        r_ik2, r_base = paired(lambda: arm.ik_branches(T), lambda: base.ik_branches(Tb),
                               repeat=repeat)
        sols, ok = arm.ik_branches(T[:1000])
        gap = np.abs(np.angle(np.exp(1j * (sols - q[:1000, None, :])))).max(axis=-1)
        out[name] = {
            "solver": "opw" if getattr(arm, "opw", None) is not None else arm.ik_solver.name,
            "ik_us_per_pose": r_ik["median_s"] / n * 1e6,
            "fk_us_per_pose": r_fk["median_s"] / n * 1e6,
            "ik_vs_fk": r_ik["median_s"] / r_fk["median_s"],
            "ik_vs_table1_ik": r_ik2["median_s"] / r_base["median_s"],
            "generating_joints_max_gap_rad": float(np.where(ok, gap, np.inf).min(axis=1).max()),
            "solutions_per_pose": float(ok.sum(axis=1).mean()),
        }
    out["ik_arms_worst_us_per_pose"] = max(v["ik_us_per_pose"] for v in out.values()
                                           if isinstance(v, dict))
    return {"ik_arms": out}


# ---------------------------------------------------------------------------------------------
# Closed-loop IK of the helix: our law, eq. (13) at 1 kHz, mink
# ---------------------------------------------------------------------------------------------
def _mink_helix(cell, res, tol: float, max_iter: int = 60) -> dict:
    """mink solving every sample of our law's helix to the same tolerance, on the cell MJCF.

    Tasks: the torch tip in work_frame (position, and the two axis directions: roll about the
    torch axis free -- its orientation target is the current pose turned onto the set axis),
    and the positioner joint at our downhand angle (a posture task on that joint only). One
    mink solve_ik (daqp) + integrate per iteration, until |e_pos| < tol and axis error < tol.
    """
    import mink

    from dualweld_sim.kinematics.clik.targets import torch_axis_frame
    from dualweld_sim.seams.helix import Helix
    from dualweld_sim.cells.my2019_positioner.model import JOINT_NAMES, build_model

    model = build_model()
    qadr = np.array([model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)]
                     for n in JOINT_NAMES])
    tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "torch_tip")
    wf = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "work_frame")
    d = mujoco.MjData(model)

    def site_in_work(qpos):
        d.qpos[:] = qpos
        mujoco.mj_kinematics(model, d)
        Rw, pw = d.site_xmat[wf].reshape(3, 3), d.site_xpos[wf]
        Rt, pt = d.site_xmat[tip].reshape(3, 3), d.site_xpos[tip]
        return Rw.T @ Rt, Rw.T @ (pt - pw)

    # the MJCF must have our kinematics before anything is timed
    rng = np.random.default_rng(1)
    gap = 0.0
    for qq in rng.uniform(cell.lower, cell.upper, size=(50, 7)):
        qpos = np.zeros(model.nq)
        qpos[qadr] = qq
        R, p = site_in_work(qpos)
        T = cell.fk_tool_in_work(qq)
        gap = max(gap, float(np.abs(R - T[:3, :3]).max()), float(np.abs(p - T[:3, 3]).max()))
    assert gap < 1e-9, f"cell MJCF disagrees with fdv8.make_cell() by {gap}"

    helix = Helix()
    t = res.t
    P = helix.position(t)
    A = torch_axis_frame(helix, t)[..., 2]
    conf = mink.Configuration(model)
    task = mink.RelativeFrameTask("torch_tip", "site", "work_frame", "site", position_cost=1.0,
                                  orientation_cost=1.0, gain=1.0)
    cost = np.zeros(model.nv)
    cost[model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT,
                                            "positioner/joint1")]] = 1.0
    posture = mink.PostureTask(model, cost=cost, gain=1.0)
    qpos = np.zeros(model.nq)
    qpos[qadr] = res.q[0]
    conf.update(qpos)
    iters, steps, failed = [], 0, 0
    t0 = time.perf_counter()
    for k in range(len(t)):
        target_q = conf.q.copy()
        target_q[qadr[-1]] = res.q[k, -1]
        posture.set_target(target_q)
        for it in range(max_iter + 1):
            R, p = site_in_work(conf.q)
            a = R[:, 2]
            e_pos = float(np.linalg.norm(P[k] - p))
            e_ax = float(np.arctan2(np.linalg.norm(np.cross(a, A[k])), a @ A[k]))
            if e_pos < tol and e_ax < tol:
                break
            if it == max_iter:
                failed += 1
                break
            # orientation target: the current torch frame turned onto the set axis (roll free)
            v = np.cross(a, A[k])
            s = np.linalg.norm(v)
            Rt = R
            if s > 1e-15:
                ang = np.arctan2(s, a @ A[k])
                kx = v / s
                K = np.array([[0, -kx[2], kx[1]], [kx[2], 0, -kx[0]], [-kx[1], kx[0], 0]])
                Rt = (np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K) @ R
            task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(Rt),
                                                                   P[k]))
            vel = mink.solve_ik(conf, [task, posture], 1.0, "daqp", damping=1e-12)
            conf.integrate_inplace(vel, 1.0)
            steps += 1
        iters.append(it)
    wall = time.perf_counter() - t0
    return {"mink_s": wall, "mink_samples": len(t), "mink_solve_steps": steps,
            "mink_us_per_step": wall / max(steps, 1) * 1e6,
            "mink_us_per_sample": wall / len(t) * 1e6,
            "mink_mean_iterations": float(np.mean(iters)), "mink_unconverged_samples": failed,
            "mink_model": "dualweld_sim.cells.my2019_positioner.model.build_model() (models/fdv8 + "
                          "models/rotary_positioner)", "mink_model_agreement": gap}


def bench_clik(quick: bool) -> dict:
    from dualweld_sim.kinematics.clik.options import OurLawOptions
    from dualweld_sim.kinematics.clik.our_law import our_law
    from dualweld_sim.kinematics.clik.paper_law import paper_law
    from dualweld_sim.kinematics.clik.start import solve_start
    from dualweld_sim.robots import fdv8
    from dualweld_sim.seams.helix import Helix

    cell, helix = fdv8.make_cell(), Helix()
    out: dict = {}
    t0 = time.perf_counter()
    q0 = solve_start(cell, helix)
    out["clik_start_s"] = time.perf_counter() - t0
    box: dict = {}

    def ours():
        box["res"] = our_law(cell, helix, q0=q0)

    r = timeit(ours, repeat=3 if quick else 5)
    res = box["res"]
    out["clik_helix"] = r
    out["clik_helix_s"] = r["median_s"]
    out["clik_helix_with_start_s"] = r["median_s"] + out["clik_start_s"]
    out["clik_samples"] = int(len(res.t))
    out["clik_all_converged"] = bool(np.all(np.isfinite(res.q)))
    out["clik_mean_iterations"] = float(res.iterations.mean())
    out["clik_max_iterations"] = int(res.iterations.max())
    out["clik_us_per_sample"] = out["clik_helix_s"] / len(res.t) * 1e6
    out["clik_max_path_error_m"] = res.max_path_error
    # the extrapolated initial guesses must not change the law: same pass started from the
    # previous sample at every sample (3 Newton iterations each), untimed
    plain = our_law(cell, helix, q0=q0, opts=OurLawOptions(extrapolation=0))
    out["clik_plain_start_mean_iterations"] = float(plain.iterations.mean())
    out["clik_q_gap_vs_plain_start_rad"] = float(np.abs(res.q - plain.q).max())
    assert out["clik_q_gap_vs_plain_start_rad"] < 1e-4, out["clik_q_gap_vs_plain_start_rad"]
    box2: dict = {}

    def paper():
        box2["res"] = paper_law(cell, q0, helix)

    r = timeit(paper, repeat=1 if quick else 3, warmup=0)
    pres = box2["res"]
    out["paper_law_1khz"] = r
    out["paper_law_1khz_s"] = r["median_s"]
    out["paper_law_max_path_error_m"] = pres.max_path_error
    out["clik_speedup_vs_paper_law"] = r["median_s"] / out["clik_helix_s"]
    # < 1: our converged law is that much more accurate than eq. (13) at 1 kHz
    out["clik_error_ratio_vs_paper"] = res.max_path_error / pres.max_path_error
    out["clik_speedup_vs_mink"] = None
    try:
        m = _mink_helix(cell, res, tol=OurLawOptions().tol_pos)
        out.update(m)
        out["clik_speedup_vs_mink"] = m["mink_s"] / out["clik_helix_s"]
    except Exception as exc:
        out["mink_peer_error"] = _err(exc)
    return out


# ---------------------------------------------------------------------------------------------
# Seam 2 without video: plan + simulate + check, and the bare MuJoCo loops
# ---------------------------------------------------------------------------------------------
def bench_seam2(quick: bool) -> dict:
    from dualweld_sim import pipeline, scene
    from dualweld_sim.checks.geometry import ClearanceProbe, evaluate_samples, geom_groups, \
        pair_category
    from dualweld_sim.cells.zhang2012.planner import plan_pass
    from dualweld_sim.sim import simulate as simmod

    sc = scene.load()
    out: dict = {}
    runs = []
    with tempfile.TemporaryDirectory() as d:
        def run():
            t0 = time.perf_counter()
            rr = pipeline.run(sc, Path(d) / "out", video=False, progress=False)
            runs.append((time.perf_counter() - t0, rr.timings, rr.report["passed"]))

        run()  # warm-up
        runs.clear()
        for _ in range(3):
            run()
    walls = [w for w, _, _ in runs]
    parts = {k: statistics.median(t[k] for _, t, _ in runs) for k in runs[0][1]}
    # plan + simulate + check: the checks are the geometry (clearance and collision of the
    # planned and the simulated joints) and the evaluation of every check against its limit
    pcs = [t["plan_s"] + t["sim_s"] + t["geometry_s"] + t["check_s"] for _, t, _ in runs]
    out["seam2_passed"] = all(p for _, _, p in runs)
    out["seam2_run_s"] = statistics.median(pcs)  # plan + simulate + check
    out["seam2_run"] = {"median_s": statistics.median(pcs), "min_s": min(pcs),
                        "max_s": max(pcs), "runs": len(pcs)}
    out["seam2_run_total_s"] = statistics.median(walls)  # the whole `dualweld run --no-video`
    out["seam2_parts_s"] = parts

    # the same model, plan and simulation, timed alone against bare MuJoCo loops
    arm = robots.get(sc.robot_model)
    _, model = pipeline.build_cell_model(sc)
    qidx = simmod.joint_qpos_index(model, JOINT_NAMES)
    plan = plan_pass(sc, arm, clearance=ClearanceProbe(model, qidx))
    groups = geom_groups(model)

    def filt(g1, g2):
        return pair_category(groups[g1], groups[g2]) is not None

    box: dict = {}

    def ours():
        box["sim"] = simmod.simulate(model, JOINT_NAMES, plan.t, plan.q,
                                     collision_filter=filt)

    ours()
    sim = box["sim"]
    n = sim.steps
    out["sim_steps"] = n
    out["seam2_sim_time_per_wall_time"] = float(plan.t[-1] - plan.t[0]) / out["seam2_run_s"]
    # what simulate() applies at every step, for baselines with the same motion
    aidx = simmod.actuator_index(model, JOINT_NAMES)
    d = mujoco.MjData(model)
    d.qpos[qidx] = plan.q[0]
    d.ctrl[aidx] = plan.q[0]
    u = simmod.servo_inputs(model, JOINT_NAMES, plan.t, plan.q, ctrl0=d.ctrl.copy())
    C, F = u.ctrl, u.qfrc
    stepping = simmod.stepping_model(model)

    def start(m):
        mujoco.mj_resetData(m, d)
        d.qpos[qidx] = plan.q[0]
        d.ctrl[:] = C[0]
        mujoco.mj_forward(m, d)

    def bare(m=model):  # the baseline: mj_step only, same model, same number of steps
        start(m)
        for _ in range(n):
            mujoco.mj_step(m, d)

    def bare_same():  # the same motion on the model simulate() steps: the controls, nothing else
        start(stepping)
        ctrl_v, qfrc_v = d.ctrl, d.qfrc_applied
        for k in range(n):
            ctrl_v[:] = C[k]
            qfrc_v[:] = F[k]
            mujoco.mj_step(stepping, d)

    r_sim, r_bare = paired(ours, bare, repeat=3)
    r_sim1, r_bare_st = paired(ours, lambda: bare(stepping), repeat=3)
    r_sim2, r_same = paired(ours, bare_same, repeat=3)
    out["sim"] = r_sim
    out["sim_s"] = r_sim["median_s"]
    out["sim_realtime_factor"] = float(plan.t[-1] - plan.t[0]) / r_sim["median_s"]
    out["bare_step_loop_s"] = r_bare["median_s"]
    out["bare_steps_per_s"] = n / r_bare["median_s"]
    out["bare_step_loop_stepping_model_s"] = r_bare_st["median_s"]
    out["bare_same_motion_loop_s"] = r_same["median_s"]
    out["sim_loop_vs_bare"] = r_sim["median_s"] / r_bare["median_s"]
    out["sim_loop_vs_bare_stepping_model"] = r_sim1["median_s"] / r_bare_st["median_s"]
    out["sim_loop_vs_bare_same_motion"] = r_sim2["median_s"] / r_same["median_s"]
    d_same = np.abs(d.qpos - sim.qpos[-1]).max()  # bare_same ran last: its end state
    out["bare_same_motion_matches_simulate_rad"] = float(d_same)
    try:
        from mujoco import rollout

        start(stepping)
        state0 = np.empty(mujoco.mj_stateSize(stepping, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        mujoco.mj_getState(stepping, d, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        spec = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED
        uu = np.concatenate([C, F], axis=1)[None]

        def roll():  # one rollout of the precomputed controls, no feed-forward, no contact scan
            rollout.rollout(stepping, mujoco.MjData(stepping), state0[None], uu,
                            control_spec=spec)

        r_sim3, r_roll = paired(ours, roll, repeat=3)
        out["rollout_same_motion_s"] = r_roll["median_s"]
        out["sim_loop_vs_rollout"] = r_sim3["median_s"] / r_roll["median_s"]
    except Exception as exc:
        out["rollout_error"] = _err(exc)

    # collision and clearance checking per sample against bare mj_collision
    def bare_collision():
        for row in plan.q:
            d.qpos[qidx] = row
            mujoco.mj_kinematics(model, d)
            mujoco.mj_collision(model, d)

    r_chk, r_bc = paired(lambda: evaluate_samples(model, qidx, plan.q), bare_collision, repeat=3)
    ns = len(plan.q)
    out["check_us_per_sample"] = r_chk["median_s"] / ns * 1e6
    out["bare_collision_us_per_sample"] = r_bc["median_s"] / ns * 1e6
    out["check_vs_bare"] = r_chk["median_s"] / r_bc["median_s"]
    return out


# ---------------------------------------------------------------------------------------------
# Rendering against a bare mujoco.Renderer loop, and the whole MP4
# ---------------------------------------------------------------------------------------------
def bench_program(quick: bool) -> dict:
    """Export plus check of the seam-2 robot program (issue 14), beside the run it checks: the
    run (without video and plots) once, then ``dualweld export`` (read the run's files, reduce,
    write RAPID) and ``dualweld program check`` (read back, interpolate, simulate, check),
    timed together and apart; the ratio is against the run's own plan + simulate + check."""
    from dualweld_sim import pipeline, scene
    from dualweld_sim.program.check import check_program
    from dualweld_sim.program.export import write_programs
    from dualweld_sim.program.runinfo import load_run

    sc = scene.load()
    out: dict = {}
    with tempfile.TemporaryDirectory() as d:
        run_dir = Path(d) / "out"
        rr = pipeline.run(sc, run_dir, video=False, plots=False, progress=False)
        t = rr.timings
        run_s = t["plan_s"] + t["sim_s"] + t["geometry_s"] + t["check_s"]
        res: dict = {}

        def export(k=[0]):
            k[0] += 1
            write_programs(load_run(run_dir), lambda n: Path(d) / f"exp{k[0]}" / n)

        def check():
            res["r"] = check_program(run_dir / "program", run_dir)

        def both():
            export()
            check()

        repeat = 1 if quick else 3
        out["program_export"] = timeit(export, repeat=repeat)
        out["program_check"] = timeit(check, repeat=repeat)
        tot = timeit(both, repeat=repeat)
    r = res["r"][0]
    out["program_export_check"] = tot
    out["program_export_check_s"] = tot["median_s"]
    out["program_vs_run"] = tot["median_s"] / run_s
    out["program_check_passed"] = r.passed
    out["program_check_parts_s"] = r.timings
    out["program_weld_targets"] = r.metrics["weld_targets"]
    out["program_planned_weld_samples"] = r.metrics["planned_weld_samples"]
    return out


def bench_render(quick: bool, frames: int = 90) -> dict:
    from dualweld_sim import pipeline, scene
    from dualweld_sim.render import BeadPath, Frames, Overlay
    from dualweld_sim.render.video import (VideoSettings, _ensure_offscreen_buffer,
                                          make_renderer, render_pass)

    sc = scene.load()
    _, model = pipeline.build_cell_model(sc)
    out: dict = {}
    s = VideoSettings(width=sc.output.width, height=sc.output.height, fps=sc.output.fps)
    out["render_settings"] = {"width": s.width, "height": s.height, "shadows": s.shadows,
                              "reflections": s.reflections, "camera": s.camera}
    # a welding stretch of seam 2 (joints from the plan; the bead grows over the frames)
    from dualweld_sim.checks.geometry import ClearanceProbe
    from dualweld_sim.cells.zhang2012.planner import plan_pass
    from dualweld_sim.sim.simulate import joint_qpos_index

    qidx = joint_qpos_index(model, JOINT_NAMES)
    plan = plan_pass(sc, robots.get(sc.robot_model), clearance=ClearanceProbe(model, qidx))
    rows = np.linspace(400, 2200, frames).astype(int)
    qpos = np.zeros((frames, model.nq))
    qpos[:, qidx] = plan.q[rows]
    times = np.arange(frames) / s.fps
    counts = np.linspace(0, len(plan.seam_p), frames)
    overlay = [[f"{sc.name}   t = {t:6.2f} s   weld_arc1", "checks: all passing"] for t in times]
    # both loops draw with the same renderer: its GL context and shader compilation (paid
    # once per process, measured here) are not per-frame work
    t0 = time.perf_counter()
    renderer = make_renderer(model, s)
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, s.camera)
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    renderer.update_scene(d, camera=cam)
    img = renderer.render()
    out["render_setup_s"] = time.perf_counter() - t0  # GL context + first frame

    def bare():
        for i in range(frames):
            d.qpos[:] = qpos[i]
            mujoco.mj_kinematics(model, d)
            mujoco.mj_comPos(model, d)
            mujoco.mj_camlight(model, d)
            renderer.update_scene(d, camera=cam)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = s.shadows
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = s.reflections
            renderer.render(out=img)

    with tempfile.TemporaryDirectory() as tmp:
        def ours():
            render_pass(model, Frames(times, qpos), Path(tmp) / "bench.mp4",
                        bead=BeadPath(plan.seam_p, normals=plan.seam_n, count=counts),
                        overlay=Overlay(overlay, ok=[True] * frames), settings=s,
                        renderer=renderer)

        r_ours, r_bare = paired(ours, bare, repeat=3)
    renderer.close()
    out["render_frames"] = frames
    out["bare_render_fps"] = frames / r_bare["median_s"]
    out["render_fps"] = frames / r_ours["median_s"]
    out["render_vs_bare"] = out["render_fps"] / out["bare_render_fps"]
    # the look options, measured here (bare renderer, same frames)
    looks = {}
    for (w, h), sh in [((1280, 720), True), ((640, 480), False), ((640, 480), True)]:
        _ensure_offscreen_buffer(model, w, h)
        rr = mujoco.Renderer(model, h, w, max_geom=s.max_geom)
        im = np.empty((h, w, 3), dtype=np.uint8)
        nf = max(10, frames // 3)

        def look(rr=rr, im=im, sh=sh, nf=nf):
            for i in range(nf):
                d.qpos[:] = qpos[i]
                mujoco.mj_kinematics(model, d)
                mujoco.mj_comPos(model, d)
                mujoco.mj_camlight(model, d)
                rr.update_scene(d, camera=cam)
                rr.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = sh
                rr.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = sh
                rr.render(out=im)

        looks[f"{w}x{h}_{'shadows_reflections' if sh else 'plain'}_fps"] = \
            nf / timeit(look, repeat=1)["median_s"]
        rr.close()
    looks[f"{s.width}x{s.height}_plain_fps"] = out["bare_render_fps"]
    out["render_look_fps"] = looks
    if not quick:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            rr = pipeline.run(sc, Path(tmp) / "out", video=True, progress=False)
            wall = time.perf_counter() - t0
        nfr = int(np.floor((plan.t[-1] + 1e-9) * s.fps)) + 1
        out["mp4_seam2_s"] = rr.timings.get("video_s")
        out["mp4_seam2_frames"] = nfr
        out["mp4_seam2_fps"] = nfr / rr.timings["video_s"] if rr.timings.get("video_s") else None
        out["seam2_run_with_video_s"] = wall
    return out


# ---------------------------------------------------------------------------------------------
# Scaling: time against path samples (1x, 4x, 16x) and against seams (1, 3)
# ---------------------------------------------------------------------------------------------
def bench_scaling(quick: bool) -> dict:
    from dualweld_sim import pipeline, scene

    base = scene.load()
    out: dict = {"samples": [], "seams": {}}
    factors = (1, 4) if quick else (1, 4, 16)
    with tempfile.TemporaryDirectory() as tmp:
        for f in factors:
            # slower travel: f times the welding samples (the transitions stay as they are)
            sc = dataclasses.replace(base, weld=dataclasses.replace(base.weld,
                                                                    speed=base.weld.speed / f))
            t0 = time.perf_counter()
            rr = pipeline.run(sc, Path(tmp) / f"x{f}", video=False, progress=False)
            wall = time.perf_counter() - t0
            tm = rr.timings
            n = int(round(rr.report["metrics"]["pass_time_s"] / sc.motion.dt)) + 1
            out["samples"].append({"factor": f, "samples": n,
                                   "plan_s": tm["plan_s"], "sim_s": tm["sim_s"],
                                   "check_s": tm["check_s"],
                                   "geometry_s": tm["geometry_s"],
                                   "plan_sim_check_s": tm["plan_s"] + tm["sim_s"]
                                   + tm["geometry_s"] + tm["check_s"],
                                   "total_s": wall, "passed": rr.report["passed"],
                                   "failed_checks": rr.report.get("failed_checks")})
        s0 = out["samples"][0]
        for row in out["samples"]:
            row["us_per_sample"] = row["plan_sim_check_s"] / row["samples"] * 1e6
            row["time_ratio"] = row["plan_sim_check_s"] / s0["plan_sim_check_s"]
            row["sample_ratio"] = row["samples"] / s0["samples"]
        # seams: seam 2 alone, then the three bundled seam scenes one after another
        names = ["zhang2012_seam1.toml", "zhang2012_seam2.toml", "zhang2012_seam3.toml"]
        per = {}
        for nm in names:
            sc = scene.load(ROOT / "scenes" / nm)
            t0 = time.perf_counter()
            rr = pipeline.run(sc, Path(tmp) / nm, video=False, progress=False)
            per[nm] = {"s": time.perf_counter() - t0, "passed": rr.report["passed"],
                       "planned": "failure" not in rr.report}
        out["seams"] = {"one_seam_s": per[names[1]]["s"],
                        "three_seams_s": sum(v["s"] for v in per.values()), "per_scene": per}
        out["seams"]["ratio"] = out["seams"]["three_seams_s"] / out["seams"]["one_seam_s"]
    return out


def bench_sweep(quick: bool) -> dict:
    """``dualweld sweep`` on a LocalCluster: 16 seam-2 cases (spot sigma 0.05 mm, seed 1; 4
    with --quick) on 1 worker and on 2 (separate output folders, nothing cached): the speed-up,
    and the overhead per case (the 1-worker sweep's wall time less its cluster start and the
    cases' own run times, per case, against a case's own run time: scene load + pipeline.run
    as timed inside the worker)."""
    from dualweld_sim.sweep import cases as cases_mod, engine, run as sweep_run, spec

    n = 4 if quick else 16
    out: dict = {"cases": n}
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "bench_sweep.toml"
        f.write_text(f'[sweep]\nscene = "zhang2012_seam2"\nkind = "monte_carlo"\ncases = {n}\n'
                     'seed = 1\n[vary]\n"weld.spot_mm" = { sigma = [0.05, 0.05, 0.05] }\n')
        todo = cases_mod.resolve(spec.read(f))
        for workers in (1, 2):
            t0 = time.perf_counter()
            with engine.client(None, workers) as c:
                t_start = time.perf_counter() - t0
                t1 = time.perf_counter()
                done = sweep_run.run_cases(c, Path(tmp) / f"w{workers}", todo, 600.0,
                                           label=f"bench sweep ({workers} worker)")
                wall = time.perf_counter() - t1
            own = [done[k.id]["wall_s"] for k in todo]
            out[f"workers{workers}"] = {"cluster_start_s": t_start, "cases_wall_s": wall,
                                        "case_own_s_median": statistics.median(own),
                                        "case_own_s_sum": sum(own),
                                        "errors": sum("error" in done[k.id] for k in todo)}
        w1, w2 = out["workers1"], out["workers2"]
        out["sweep_speedup_2_vs_1"] = w1["cases_wall_s"] / w2["cases_wall_s"]
        out["sweep_overhead_per_case_ratio"] = (w1["cases_wall_s"] - w1["case_own_s_sum"]) / n \
            / w1["case_own_s_median"]
    return out


def machine() -> dict:
    info = {"python": platform.python_version(), "platform": platform.platform(),
            "cpus": os.cpu_count(), "numpy": np.__version__, "mujoco": mujoco.__version__,
            "MUJOCO_GL": os.environ.get("MUJOCO_GL")}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                info["cpu"] = line.split(":", 1)[1].strip()
                break
        info["loadavg_at_start"] = os.getloadavg()
    except OSError:
        pass
    from importlib import metadata

    for dist in ("roboticstoolbox-python", "mink", "daqp"):
        try:
            info[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            info[dist] = None
    return info


CASES = {"ik": lambda q: bench_ik_fk(), "ik_arms": bench_ik_arms, "clik": bench_clik, "seam2": bench_seam2,
         "program": bench_program, "sweep": bench_sweep, "render": bench_render, "scaling": bench_scaling}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--quick", action="store_true",
                    help="fewer repeats, no MP4, scaling to 4x only")
    ap.add_argument("--only", default=",".join(CASES), help="comma-separated cases")
    args = ap.parse_args()
    res: dict = {"command": "python scripts/bench.py " + " ".join(sys.argv[1:]),
                 "machine": machine()}
    for name in args.only.split(","):
        t0 = time.perf_counter()
        try:
            res.update(CASES[name](args.quick))
        except Exception as exc:  # report the case as failed, keep the others
            res[f"{name}_error"] = _err(exc)
        res.setdefault("case_wall_s", {})[name] = time.perf_counter() - t0
        if not args.json:
            print(f"[{name} done in {res['case_wall_s'][name]:.1f} s]", file=sys.stderr)
    for key in ("ik_us_per_pose", "ik_speedup_vs_peer", "fk_us_per_pose", "clik_helix_s",
                "clik_speedup_vs_mink", "seam2_run_s", "program_export_check_s",
                "sim_loop_vs_bare", "check_vs_bare",
                "render_vs_bare", "mp4_seam2_s"):
        res.setdefault(key, None)
    if args.json:
        print(json.dumps(res, indent=2, default=float))
    else:
        for k, v in res.items():
            if isinstance(v, dict) and "median_s" in v:
                v = (f"median {v['median_s']:.4f} s  min {v['min_s']:.4f}  max {v['max_s']:.4f}"
                     f"  ({v['runs']} runs)")
            print(f"{k:34s} {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
