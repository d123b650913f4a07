"""A whole pass of the robot + positioner cell: home -> above the seam start -> approach ->
weld the helix (re-timed with smooth ramps) -> retract -> robot home.

Every sample of the approach, the weld and the retract is solved by our converged 5-D law with
downhand and joint-limit avoidance in the null space (``kinematics.clik.follow``); the moves
from and to home are jerk-limited straight joint-space moves (``planning.timing.line_move``). Joints ``q = [J1..J6, P]`` (rad); targets in the
table frame W (m). The positioner stays where the weld left it (a turning table needs no
return to zero; unwinding is a loading-station matter).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ...errors import IKFailed, InputError
from ...kinematics.clik.follow import follow
from ...kinematics.clik.options import OurLawOptions
from ...kinematics.clik.start import START_SEEDS, solve_start_at
from ...kinematics.clik.targets import TaskTargets, helix_targets, seam_targets
from ...robots.fdv8 import RedundantCell
from .scene import PositionerScene
from ...seams.base import resample_arclength
from ...seams.helix import Helix
from ...planning.timing import line_move, round_up, weld_profile
from ...planning.plan import Plan, PlanFailure, Segment

log = logging.getLogger(__name__)
ROBOT = "fdv8+positioner"
#: the pass's dwell segments (arc on, torch at rest on the seam; ``[schedule]``)
DWELL_SEGMENTS = ("start_dwell", "crater_dwell")


@dataclass(frozen=True)
class HelixPlanDetail:
    """What this cell's planner records beside the common :class:`Plan` (whose q is (N, 7|8)
    rad, robot then positioner; seam arrays in W): seam_tau (M,) the helix time of eq. (14) (or
    arc length / speed) at each welding sample, iterations (N,) Newton iterations per sample,
    q_start the configuration on the seam start."""

    seam_tau: np.ndarray
    iterations: np.ndarray
    q_start: np.ndarray


def _helix_plan(t: np.ndarray, q: np.ndarray, segments: list[Segment], weld_index: np.ndarray,
                seam: tuple, T_S_T1: np.ndarray, detail: HelixPlanDetail,
                failure: PlanFailure | None, process: dict | None = None) -> Plan:
    seam_p, seam_t, seam_n = seam
    m = len(seam_p)
    extra = {k: (v[:m] if isinstance(v, np.ndarray) else v) for k, v in (process or {}).items()}
    return Plan(t=t, q=q, segments=segments, weld_index=weld_index, seam_p=seam_p,
                seam_t=seam_t, seam_n=seam_n, seam_time=t[weld_index >= 0], T_S_T1=T_S_T1,
                failure=failure, detail=detail, **extra)


def woven(scene: PositionerScene, tg: TaskTargets, t: np.ndarray, s: np.ndarray,
          speed: float) -> tuple[TaskTargets, dict]:
    """The weld targets with the scene's [weave] added to the tip's points (the torch axis and
    the seam normal kept: downhand holds for the seam) and the Plan's weave fields; unchanged
    and {} without a weave. The weave runs across the groove perpendicular to the tangent t
    (N, 3) and the torch axis (the target frame's third column), towards n x t; s (N,) m."""
    if scene.weave is None:
        return tg, {}
    try:
        w = scene.weave.at_speed(speed)
    except ValueError as exc:
        raise InputError(f"{scene.path.name}: [weave] {exc}") from None
    lat = np.cross(t, tg.F[:, :, 2])
    lat = np.where(np.sum(lat * np.cross(tg.n, t), axis=1, keepdims=True) < 0, -lat, lat)
    lat /= np.linalg.norm(lat, axis=1, keepdims=True)
    x, y = w.offsets(s - s[0])
    p = tg.p + y[:, None] * lat + x[:, None] * t
    return TaskTargets(p, tg.F, tg.n), {"seam_weave": np.stack([x, y], -1), "seam_lateral": lat,
                                        "seam_s": s - s[0], "weave": scene.weave}


def helix_of(scene: PositionerScene) -> Helix:
    h = scene.helix
    return Helix(radius=h.radius, omega=h.omega, feed=h.feed, x0=h.x0, duration=h.duration)


def options(scene: PositionerScene) -> OurLawOptions:
    return OurLawOptions(tol_pos=scene.tol_pos, tol_axis=scene.tol_axis)


def seam_torch_frame(tangent: np.ndarray, normal: np.ndarray, F: np.ndarray) -> np.ndarray:
    """The set torch frame F (3, 3) (columns u1, u2, axis; see targets.torch_frame) in the seam
    frame (x = tangent, y = n x t, z = normal) as a 4x4 whose z column is the axis: the same at
    every sample, since the set angles are fixed relative to the seam frame."""
    R_S = np.column_stack([tangent, np.cross(normal, tangent), normal])
    T = np.eye(4)
    T[:3, :3] = R_S.T @ F
    return T


def _lifted(targets: TaskTargets, lift: np.ndarray) -> TaskTargets:
    """Targets moved back along the torch axis by ``lift`` (N,) m."""
    a = targets.F[..., 2]
    return TaskTargets(p=targets.p - lift[:, None] * a, F=targets.F, n=targets.n)


def _repeat(tg: TaskTargets, k: int) -> TaskTargets:
    return TaskTargets(p=np.repeat(tg.p, k, 0), F=np.repeat(tg.F, k, 0),
                       n=np.repeat(tg.n, k, 0))


def workpiece_parts(scene: PositionerScene) -> tuple:
    """The scene's mesh parts (trimesh), scaled and placed in the table frame W (m): as
    resolved with the scene, else loaded here."""
    from ...seams.from_scene import load_parts

    return scene.parts.meshes or tuple(load_parts(scene.parts))


def geometry_seam(scene: PositionerScene, parts: tuple | None = None):
    """The scene's seam from geometry as a Seam (point/normal in W), starting at its start."""
    from ...seams.saddle import SaddleSeam, intersection_from_meshes

    spec = scene.seam
    if spec.kind == "saddle":
        return SaddleSeam(spec.main_radius, spec.branch_radius,
                          branch_axis_offset=spec.branch_offset, branch_angle=spec.branch_angle,
                          u_range=(spec.start, spec.start + 2 * np.pi), pose=scene.parts.T_u_part)
    parts = workpiece_parts(scene) if parts is None else parts
    i, j = spec.parts
    return intersection_from_meshes(parts[i], parts[j])


def _weld_targets(scene: PositionerScene, dt: float, work: float, travel: float,
                  parts: tuple | None):
    """Weld targets, the seam's path parameter at each sample (helix time or s / speed), the
    seam points (woven, with a [weave]), tangents and normals (M, 3) in W and the Plan's weave
    fields (``woven``)."""
    if scene.seam is None:
        helix = helix_of(scene)
        speed = float(np.linalg.norm(helix.velocity(0.0)))
        prof = weld_profile(speed * helix.duration, speed, scene.ramp, dt)
        tau = prof.s / speed
        S = helix.seam_frame(tau)
        tg, process = woven(scene, helix_targets(helix, tau, work, travel), S[..., 0], prof.s,
                            speed)
        return tg, tau, tg.p, S[..., 0], S[..., 1], process
    seam = geometry_seam(scene, parts)
    length = resample_arclength(seam, s_query=np.array([0.0, 1e9])).length
    prof = weld_profile(length, scene.seam.speed, scene.ramp, dt)
    fr = resample_arclength(seam, s_query=prof.s)
    tg, process = woven(scene, seam_targets(fr.p, fr.t, fr.n, work, travel), fr.t, prof.s,
                        scene.seam.speed)
    return tg, prof.s / scene.seam.speed, tg.p, fr.t, fr.n, process


def downhand_positioner_angles(cell: RedundantCell, p_w: np.ndarray, n_w: np.ndarray,
                               starts: int = 8) -> list[np.ndarray]:
    """Positioner angles (n_p,) that turn the seam normal n_w (W) straight up, nearest the
    robot first (by the seam point's distance from the robot base, p_w in W).

    A small least-squares problem per start (scipy), for seeding the start solve: the CLIK then
    keeps the normal up along the seam.
    """
    from scipy.optimize import least_squares

    nr, n_p = cell.robot.n, cell.positioner.n
    lo, hi = cell.lower[nr:], cell.upper[nr:]

    def resid(x: np.ndarray) -> np.ndarray:
        q = np.concatenate([np.zeros(nr), x])
        return cell.fk_work(q)[:3, :3] @ n_w - np.array([0.0, 0.0, 1.0])

    sols: list[np.ndarray] = []
    grid = np.linspace(-np.pi, np.pi, starts, endpoint=False)
    for k in range(starts):
        x0 = np.full(n_p, grid[k]) if n_p == 1 else np.array([0.0, grid[k]])
        res = least_squares(resid, np.clip(x0, lo, hi), bounds=(lo, hi), xtol=1e-14,
                            ftol=1e-14, gtol=1e-14)
        if np.linalg.norm(res.fun) < 1e-8 and not any(np.allclose(res.x, x, atol=1e-6)
                                                       for x in sols):
            sols.append(res.x)

    def reach(x: np.ndarray) -> float:
        T = cell.fk_work(np.concatenate([np.zeros(nr), x]))
        return float(np.linalg.norm(T[:3, :3] @ p_w + T[:3, 3]))

    return sorted(sols, key=reach)


#: torch rolls about its axis (rad) tried for the start seeds of an arm robot
SEED_ROLLS = np.deg2rad(np.arange(0.0, 360.0, 45.0))
#: at most this many start seeds (the farthest from the joint limits first)
MAX_ARM_SEEDS = 8


def arm_start_seeds(cell: RedundantCell, p_w: np.ndarray, F_w: np.ndarray,
                    positioner: list[np.ndarray]) -> tuple[np.ndarray, ...]:
    """Start seeds (n,) for an arm robot (``cell.robot.arm``, torch ``cell.robot.tool``): its
    closed-form (or DLS) IK of the torch on the seam start (tip p_w, frame F_w: columns u1,
    u2, axis, in W) for each positioner angle of ``positioner`` and each torch roll of
    SEED_ROLLS, in range, distinct, the farthest from the joint limits first."""
    arm, tool = cell.robot.arm, cell.robot.tool
    nr = cell.robot.n
    lo, hi = cell.robot.lower, cell.robot.upper
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    inv_tool = np.linalg.inv(tool)
    found: list[np.ndarray] = []
    for x in positioner:
        T_B_W = cell.fk_work(np.concatenate([np.zeros(nr), x]))
        for roll in SEED_ROLLS:
            c, s = np.cos(roll), np.sin(roll)
            T = np.eye(4)
            T[:3, :3] = F_w @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            T[:3, 3] = p_w
            for q in arm.ik(T_B_W @ T @ inv_tool):
                q = np.asarray(q, dtype=float)
                if np.all((q >= lo) & (q <= hi)):
                    found.append(np.concatenate([q, x]))
    found.sort(key=lambda q: float(np.sum(((q[:nr] - mid) / half) ** 2)))
    out: list[np.ndarray] = []
    for q in found:
        if all(np.abs(q - o).max() > 0.2 for o in out):
            out.append(q)
        if len(out) == MAX_ARM_SEEDS:
            break
    return tuple(out)


def _check_schedule(scene: PositionerScene) -> None:
    """This pass has one weld segment, "weld", at the seam's own speed."""
    for name, sch in scene.schedule.segments.items():
        if name != "weld":
            raise InputError(f"{scene.path.name}: [[schedule.segments]] segment {name!r} is not "
                             "a weld segment of this pass (its weld segment: weld)")
        if sch.speed is not None:
            raise InputError(f"{scene.path.name}: [[schedule.segments]] speed_mm_s: this cell "
                             "welds at the seam's speed ([weld] speed_mm_s, or the helix's)")


def plan_helix_pass(scene: PositionerScene, cell: RedundantCell,
                    parts: tuple | None = None) -> Plan:
    """Plan the scene's pass (the helix, or a seam from geometry on ``parts``); a sample that
    cannot be solved ends the plan with a failure."""
    _check_schedule(scene)
    opts = options(scene)
    dt = scene.dt
    work, travel = scene.work_angle, scene.travel_angle
    weld_tg, tau, seam_p, seam_t, seam_n, process = _weld_targets(scene, dt, work, travel,
                                                                   parts)
    seam = (seam_p, seam_t, seam_n, process)
    T_S_T1 = seam_torch_frame(seam_t[0], seam_n[0], weld_tg.F[0])
    vmax = cell.max_speed * scene.motion.transition_speed_fraction
    amax = scene.motion.max_accel
    empty = np.zeros((0, 3))

    def failed(segment: str, detail: str, q_start=None) -> Plan:
        """Nothing could be planned: the seam start (or the approach to it) is out of reach."""
        info = HelixPlanDetail(np.zeros(0), np.zeros(0, dtype=int),
                               np.zeros(cell.n) if q_start is None else q_start)
        return _helix_plan(np.zeros(0), np.zeros((0, cell.n)), [], np.zeros(0, dtype=int),
                           (empty, empty, empty), T_S_T1, info,
                           PlanFailure(0.0, segment, "reach", ROBOT, detail))

    start_tg = TaskTargets(*(x[:1] for x in weld_tg))
    end_tg = TaskTargets(*(x[-1:] for x in weld_tg))
    seeds = START_SEEDS
    pos_seeds = [np.zeros(cell.positioner.n)]
    if cell.positioner.n > 1:  # seed the positioner with its downhand angles
        pos_seeds = downhand_positioner_angles(cell, start_tg.p[0], start_tg.n[0])[:2]
        seeds = tuple(np.concatenate([s[:cell.robot.n], x]) for x in pos_seeds
                      for s in START_SEEDS)
    if cell.robot.arm is not None:  # an arm robot: seeds from its own closed-form IK
        seeds = arm_start_seeds(cell, start_tg.p[0], start_tg.F[0], pos_seeds)
        if not seeds:
            return failed("weld", "no configuration on the seam start: the robot "
                          f"({cell.robot.name}) reaches the seam start "
                          f"{np.round(start_tg.p[0] * 1e3, 1).tolist()} mm (W) with no torch "
                          "roll (its IK has no in-range solution there)")
    try:
        q_start = solve_start_at(cell, TaskTargets(start_tg.p[0], start_tg.F[0],
                                                   start_tg.n[0]), opts=opts, seeds=seeds)
    except IKFailed as exc:
        return failed("weld", f"no configuration on the seam start: {exc}")

    # approach along the torch axis: lift -> 0 with the same C2 ramps
    app = weld_profile(scene.lift, scene.motion.approach_speed, min(scene.ramp, 0.5), dt)
    approach_tg = _lifted(_repeat(start_tg, len(app.s)), scene.lift - app.s)
    retract_tg = _lifted(_repeat(end_tg, len(app.s)), app.s)

    # solve from the weld start backwards up the approach (so it ends on q_start's branch),
    # then the approach forwards from its top, the weld and the retract
    up = follow(cell, TaskTargets(*(x[::-1] for x in approach_tg)), q_start, dt, opts=opts)
    if up.failure is not None:
        return failed("approach", str(up.failure), q_start=q_start)
    q_pre = up.q[-1]
    pieces: list[tuple[str, bool, np.ndarray, np.ndarray]] = []  # (name, welding, q, iters)
    home = scene.home
    jmax = scene.motion.max_jerk
    move = _air_move(home, q_pre, vmax, amax, jmax, dt)
    pieces.append(("move_to_start", False, move, np.zeros(len(move), dtype=int)))
    t_now = (len(move) - 1) * dt
    sch = scene.schedule.for_segment("weld")
    for name, welding, tg in (("approach", False, approach_tg), ("weld", True, weld_tg),
                              ("retract", False, retract_tg)):
        q_from = pieces[-1][2][-1]
        dwell = sch.start_dwell if name == "weld" else sch.crater_dwell if name == "retract" \
            else 0.0
        if dwell > 0.0:  # arc on, torch at rest on the seam's start / end
            n_hold = int(round(round_up(dwell, dt) / dt)) + 1
            pieces.append(("start_dwell" if name == "weld" else "crater_dwell", False,
                           np.tile(q_from, (n_hold, 1)), np.zeros(n_hold, dtype=int)))
            t_now += (n_hold - 1) * dt
        res = follow(cell, tg, q_from, dt, t0=t_now, opts=opts)
        if res.failure is None and not np.all(cell.in_range(res.q)):
            k = int(np.argmin(cell.in_range(res.q)))
            pieces.append((name, welding, res.q[:k], res.iterations[:k]))
            return _assemble(pieces, T_S_T1, seam, tau, q_start, dt, PlanFailure(
                t_now + k * dt, name, "joint_range", ROBOT,
                f"joint beyond its range at sample {k}: q = "
                f"{np.array2string(np.rad2deg(res.q[k]), precision=1)} deg"))
        if res.failure is not None:
            pieces.append((name, welding, res.q, res.iterations))
            f = res.failure
            return _assemble(pieces, T_S_T1, seam, tau, q_start, dt, PlanFailure(
                f.t, name, "not_converged", ROBOT, str(f)))
        pieces.append((name, welding, res.q, res.iterations))
        t_now += (len(res.q) - 1) * dt
    # the robot returns home; the positioner stays
    q_end = pieces[-1][2][-1]
    q_home = np.concatenate([home[:6], q_end[6:]])
    move = _air_move(q_end, q_home, vmax, amax, jmax, dt)
    pieces.append(("return_home", False, move, np.zeros(len(move), dtype=int)))
    return _assemble(pieces, T_S_T1, seam, tau, q_start, dt, None)


def _air_move(q0: np.ndarray, q1: np.ndarray, vmax: np.ndarray, amax: np.ndarray,
              jmax: np.ndarray, dt: float) -> np.ndarray:
    """The jerk-limited straight joint-space move q0 -> q1 (K, n) rad; the one sample q0 if
    there is nothing to move."""
    move = line_move(q0, q1, vmax, amax, jmax, dt)
    return np.asarray(q0, float)[None, :] if move is None else move


def _assemble(pieces, T_S_T1: np.ndarray, seam: tuple, tau: np.ndarray,
              q_start: np.ndarray, dt: float, failure: PlanFailure | None) -> Plan:
    """Join the pieces: each starts where the previous ended, so its first sample is dropped
    and its segment starts on the previous piece's last sample (seam sample 0 for the weld)."""
    qs, its, segs, weld = [], [], [], []
    n_total = 0
    for k, (name, welding, q, it) in enumerate(pieces):
        if k > 0:
            q, it = q[1:], it[1:]
        if k > 0 and not len(q):
            continue
        n = len(q)
        first = n_total - 1 if k > 0 else 0
        last = n_total + n - 1
        dwell = name in DWELL_SEGMENTS
        segs.append(Segment(name, first, last, first * dt, last * dt, welding or dwell, dwell))
        weld.append(np.arange(1, n + 1) if (welding and k > 0) else
                    np.arange(n) if welding else np.full(n, -1))
        qs.append(q)
        its.append(it)
        n_total += n
    q = np.concatenate(qs)
    weld_index = np.concatenate(weld)
    for s in segs:
        if s.welding and not s.dwell and s.i0 > 0:
            weld_index[s.i0] = 0
    m = int(weld_index.max()) + 1 if np.any(weld_index >= 0) else 0
    seam_p, seam_t, seam_n, process = seam
    return _helix_plan(np.arange(len(q)) * dt, q, segs, weld_index,
                       (seam_p[:m], seam_t[:m], seam_n[:m]), T_S_T1,
                       HelixPlanDetail(tau[:m], np.concatenate(its), q_start), failure, process)
