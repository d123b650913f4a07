"""The coordinated welding pass of the Zhang & Ouyang cell: r1 holds the torch, r2 the pipe.

Sequence (every segment starts and ends at rest, so the whole pass is C2 in every joint):

    approach  r1 lowers the torch along its axis from ``lift`` above the start to the spot
    weld_arcK r2 carries the seam under the fixed torch, seam point at the spot, normal up
    retract   r1 lifts the torch along its axis
    return    r2 turns the part back to the untwisted start (Fig. 11's return to start)
    ...       approach / weld / retract for the next arc, then r2 returns home
    r1_retreat / r1_return  only where r2's move clears no other way: r1 moves out of the way
              (home, a base turn, a further lift) before r2's move and back after it

All poses in R1 (world), metres, radians; times in s from the start of the pass.
"""
from __future__ import annotations

import heapq
import logging
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .. import transforms as tf
from ..robots.arm import Arm
from ..cells.zhang2012.scene import ZhangScene as Scene
from ..seams.base import SeamFrames, resample_arclength
from ..seams.mitre import MitreOvalSeam
from .plan import PlanFailure, Segment
from .downhand import TorchAngles, WeldSpot, torch_pose, work_frame_poses
from .timing import QUINTIC_PEAK_VEL, quintic_duration, quintic_move, round_up, smoothstep5, \
    weld_profile

log = logging.getLogger(__name__)

#: a per-sample joint step above this many times the speed limit means a branch jump
BRANCH_JUMP_FACTOR = 4.0


@dataclass(frozen=True)
class PassPlan:
    """Planned joint trajectory of both robots and the seam being welded at each sample.

    t (N,) s; q (N, 12) rad, r1 joints 1-6 then r2 joints 1-6; weld_index (N,) index into the
    seam arrays (-1 when not welding); seam_* (M, 3) in work_frame; T_u (N, 4, 4) work frame in
    R1 as planned; T_R1_T1 the torch tip pose while welding.
    """

    t: np.ndarray
    q: np.ndarray
    segments: list[Segment]
    weld_index: np.ndarray
    seam_p: np.ndarray
    seam_t: np.ndarray
    seam_n: np.ndarray
    seam_time: np.ndarray
    T_R1_T1: np.ndarray
    torch_angles: TorchAngles
    spot: WeldSpot
    failure: PlanFailure | None = None
    notes: list[str] = field(default_factory=list)


def seam_model(scene: Scene) -> MitreOvalSeam:
    """The scene's oval mitre seam in work_frame."""
    if scene.seam is not None:  # a seam from geometry: .arc(k) is piece k (seams/from_scene.py)
        return scene.seam
    return MitreOvalSeam(
        name=f"mitre{scene.seam_index}", bend_radius=scene.pipe.bend_radius,
        diameter=scene.pipe.diameter, mitre_angle=scene.pipe.mitre_angles[scene.seam_index - 1],
        alpha=scene.seam_alpha)


def _flange2_targets(scene: Scene, T_u: np.ndarray) -> np.ndarray:
    """Eq. (10): R2 flange poses in R2 for work-frame poses T_u (N, 4, 4) in R1."""
    return tf.inv(scene.T_R1_R2) @ T_u @ tf.inv(scene.T_T2_u) @ tf.inv(scene.T_E2_T2)


#: |sin(theta5)| below which a jump in the path is put down to the wrist singularity
SINGULAR_SIN5 = 0.05


def _partial_welds(q1: np.ndarray, partial: list[tuple[int, np.ndarray]], dt: float
                   ) -> tuple[np.ndarray, np.ndarray, list[Segment]]:
    """Times (N,), joints (N, 12) and segments of the weld arcs tracked before a failure, r1
    holding the torch at the spot (q1); time counts welding only, as the failure's time does."""
    rows = [np.hstack([np.tile(q1, (len(q2), 1)), q2]) for _, q2 in partial if len(q2)]
    if not rows:
        return np.zeros(1), np.zeros((1, 12)), []
    q = np.concatenate(rows)
    segments, i0 = [], 0
    for k, q2 in partial:
        if len(q2):
            i1 = i0 + len(q2) - 1
            segments.append(Segment(f"weld_arc{k}", i0, i1, i0 * dt, i1 * dt, True))
            i0 = i1 + 1
    return np.arange(len(q)) * dt, q, segments


def _jump_cause(res, i: int) -> str:
    """Why the tracked path jumps at sample i: the wrist singularity (theta5 near 0 or pi just
    before or at the jump), a change of closed-form branch, or a joint that has to move
    faster than the limit on the same branch."""
    s5 = np.abs(np.sin(res.q[max(i - 1, 0):i + 1, 4]))
    if np.any(s5 < SINGULAR_SIN5):
        return "singularity"
    if i > 0 and res.branch[i] != res.branch[i - 1]:
        return "branch_jump"
    return "joint_speed"


def _margin(arm: Arm, q: np.ndarray) -> float:
    """Smallest distance to a joint limit as a fraction of that joint's range."""
    lo, hi = arm.limits.lower, arm.limits.upper
    return float(np.min(np.minimum(q - lo, hi - q) / (hi - lo)))


def _track_score(arm: Arm, res, dt: float) -> tuple[bool, float]:
    """(usable, worst speed ratio) of a tracked joint path sampled every dt."""
    if not np.all(res.ok):
        return False, np.inf
    v = np.abs(np.diff(res.q, axis=0)) / dt / arm.limits.max_speed
    ratio = float(v.max()) if len(v) else 0.0
    return ratio <= BRANCH_JUMP_FACTOR, ratio


class _Builder:
    """Accumulates samples of consecutive segments, sharing boundary samples."""

    def __init__(self, dt: float, q0: np.ndarray):
        self.dt = dt
        self.q: list[np.ndarray] = [q0[None, :]]
        self.widx: list[np.ndarray] = [np.array([-1])]
        self.segments: list[Segment] = []
        self.n = 1

    @property
    def last(self) -> np.ndarray:
        return self.q[-1][-1]

    def add(self, name: str, q: np.ndarray, welding: bool = False,
            widx: np.ndarray | None = None) -> None:
        """Append a segment whose first sample equals the current last sample."""
        q = np.asarray(q)
        i0 = self.n - 1
        self.q.append(q[1:])
        w = np.full(len(q), -1) if widx is None else np.asarray(widx)
        if welding:
            self.widx[-1] = self.widx[-1].copy()
            self.widx[-1][-1] = w[0]
        self.widx.append(w[1:])
        self.n += len(q) - 1
        self.segments.append(Segment(name, i0, self.n - 1, i0 * self.dt, (self.n - 1) * self.dt,
                                     welding))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.concatenate(self.q)
        return np.arange(len(q)) * self.dt, q, np.concatenate(self.widx)


#: every how many samples a candidate branch is probed for clearance
CLEARANCE_STRIDE = 25
#: speed ratios of r2's arc-1 start branches within this relative tolerance tie (the wrist-flip
#: pair theta4 + pi, -theta5, theta6 + pi has the same joint speeds: equal up to rounding)
RATIO_RTOL = 1e-6
#: joint-motion lengths (weighted rad) are compared in steps of this, so rounding cannot decide
LENGTH_QUANTUM = 1e-6
#: a joint-space move (return between arcs, return home, move to start) is accepted only if its
#: clearance, probed at every sample, stays at the limit plus this reserve (m)
MOVE_CLEARANCE_RESERVE = 1e-3
#: at most this many joint-space moves are probed when choosing r2's branches
MAX_MOVE_PROBES = 32
#: rows per clearance call when probing a move (probing stops at the first chunk below)
MOVE_PROBE_CHUNK = 50
#: while r2 makes a move that does not clear with r1 lifted, r1 may wait at its home, else its
#: lifted pose turned this much (deg) about its base axis (joint 1, within its range), else
#: the torch lifted this much (m) further along its axis or straight up (tried in this order)
RETREAT_TURNS_DEG = (30.0, -30.0, 60.0, -60.0, 90.0, -90.0)
RETREAT_EXTRA = (0.15, 0.3)


def joint_path(q0: np.ndarray, q1: np.ndarray, vmax: np.ndarray, amax: np.ndarray,
               dt: float) -> np.ndarray | None:
    """Samples (K, n) of the shortest quintic rest-to-rest move q0 -> q1 within vmax, amax
    (both ends included), or None if there is nothing to move."""
    if np.max(np.abs(q1 - q0)) < 1e-12:
        return None
    T = round_up(quintic_duration(q1 - q0, vmax, amax), dt)
    tt = np.arange(int(round(T / dt)) + 1) * dt
    return quintic_move(q0, q1, tt, T)


@dataclass(frozen=True)
class TrackOption:
    """One usable r2 track of a weld arc: joints (n, 6) rad, whether its clearance probe is
    below the limit, its worst joint speed ratio and its joint-range margin (fraction)."""

    q: np.ndarray
    blocked: bool
    ratio: float
    margin: float


def ratio_classes(ratios: list[float], rtol: float = RATIO_RTOL) -> list[int]:
    """Rank of each ratio after grouping ratios within ``rtol`` of the smallest of a group."""
    order = np.argsort(ratios, kind="stable")
    cls = [0] * len(ratios)
    rank, first = -1, None
    for i in order:
        r = ratios[i]
        if first is None or r > first * (1.0 + rtol) + 1e-15:
            rank, first = rank + 1, r
        cls[i] = rank
    return cls


@dataclass(frozen=True)
class TrackChoice:
    """r2's chosen option per arc, whether every joint-space move was accepted (True when
    nothing was probed, as without a clearance probe), how many moves were probed, and whether
    the choice needed ``alt_ok`` (a move made with r1 out of the way) for some move."""

    index: list[int]
    moves_clear: bool
    probed: int
    alt: bool = False


def choose_tracks(options: list[list[TrackOption]], weights: np.ndarray,
                  home2: np.ndarray | None,
                  move_ok: Callable[[str, np.ndarray, np.ndarray], bool] | None,
                  budget: int = MAX_MOVE_PROBES,
                  alt_ok: Callable[[str, np.ndarray, np.ndarray], bool] | None = None
                  ) -> TrackChoice:
    """r2's track per arc: lexicographically the fewest weld tracks below the clearance, then
    arc 1's speed ratio (ties within RATIO_RTOL), then the least weighted joint motion of all
    the joint-space moves (to the start if ``home2`` is given, between the arcs, back home;
    home is arc 1's start otherwise), then arc 1's larger joint margin; among those, the best
    combination whose every move ``move_ok(kind, q2_from, q2_to)`` accepts ("start", "between",
    "home"). A lazy Dijkstra over (arc 1 option, arc, option): a move is probed only when the
    best partial plan so far ends with it; a refused move is dropped. If no combination passes
    within ``budget`` probed moves and ``alt_ok`` is given, the search is repeated accepting a
    move that ``move_ok`` or else ``alt_ok`` (the same move made another way, e.g. with r1 out of
    the way) accepts (``alt`` True; ``budget`` more probes; ``move_ok``'s answers are reused), so
    a combination whose plain moves all clear is always taken as without ``alt_ok``. If still
    none passes, the best ignoring the moves is returned (moves_clear False).
    """
    cls = ratio_classes([o.ratio for o in options[0]])
    n_arcs = len(options)

    def units(a: np.ndarray, b: np.ndarray) -> int:
        return round(float(np.sum(weights * np.abs(b - a))) / LENGTH_QUANTUM)

    plain: dict[tuple, bool] = {}

    def search(check: bool, alt: bool = False) -> tuple[list[int] | None, int]:
        cache: dict[tuple, bool] = {}
        probed = 0
        heap: list = []
        count = 0
        for c1, o in enumerate(options[0]):
            edge = None
            d = 0
            if home2 is not None:
                d = units(home2, o.q[0])
                edge = ("start", c1) if d else None
            cost = (int(o.blocked), cls[c1], d, round(-o.margin, 9))
            heapq.heappush(heap, (cost, count, (c1,), edge))
            count += 1
        done: set = set()
        while heap:
            cost, _, path, edge = heapq.heappop(heap)
            node = (path[0], len(path), path[-1])
            if node in done:
                continue
            if check and edge is not None:
                if edge not in cache:
                    if probed >= budget:
                        return None, probed
                    kind = edge[0]
                    if kind == "start":
                        a, b = home2, options[0][edge[1]].q[0]
                    elif kind == "between":
                        _, k, o0, o1 = edge
                        a, b = options[k][o0].q[-1], options[k + 1][o1].q[0]
                    else:
                        _, c1, k, o0 = edge
                        a = options[k][o0].q[-1]
                        b = home2 if home2 is not None else options[0][c1].q[0]
                    if edge not in plain:
                        plain[edge] = bool(move_ok(kind, a, b))
                        probed += 1
                    cache[edge] = plain[edge]
                    if alt and not cache[edge]:
                        cache[edge] = bool(alt_ok(kind, a, b))
                        probed += 1
                if not cache[edge]:
                    continue
            done.add(node)
            if len(path) == n_arcs + 1:  # back home: the best combination
                return list(path[:-1]), probed
            k = len(path) - 1
            last = options[k][path[-1]].q[-1]
            if k + 1 < n_arcs:
                for o1, opt in enumerate(options[k + 1]):
                    d = units(last, opt.q[0])
                    nxt = (cost[0] + int(opt.blocked), cost[1], cost[2] + d, cost[3])
                    heapq.heappush(heap, (nxt, count, path + (o1,),
                                          ("between", k, path[-1], o1) if d else None))
                    count += 1
            else:
                target = home2 if home2 is not None else options[0][path[0]].q[0]
                d = units(last, target)
                # the move home depends on arc 1's start only when that start is home
                key_c1 = path[0] if home2 is None else -1
                heapq.heappush(heap, ((cost[0], cost[1], cost[2] + d, cost[3]), count,
                                      path + (-1,), ("home", key_c1, k, path[-1]) if d else None))
                count += 1
        return None, probed

    if move_ok is not None:
        best, probed = search(True)
        if best is not None:
            return TrackChoice(best, True, probed)
        if alt_ok is not None:
            best, more = search(True, alt=True)
            probed += more
            if best is not None:
                return TrackChoice(best, True, probed, alt=True)
    else:
        probed = 0
    best, _ = search(False)
    return TrackChoice(best, move_ok is None, probed)


def plan_pass(scene: Scene, arm: Arm,
              clearance: Callable[[np.ndarray], float] | None = None) -> PassPlan:
    """Plan the coordinated pass of ``scene`` for two copies of ``arm`` (r1 torch, r2 part).

    ``clearance(q (K, 12)) -> m`` measures the smallest distance between bodies that must not
    touch; with it, IK branches are chosen collision-free first (Zhang & Ouyang's second
    selection rule), the joint-space moves between the arcs and home included (probed at every
    sample, ``choose_tracks``), then by speed, joint motion and joint-limit margin. Only if no
    combination's moves all clear with r1 lifted, a move may be made with r1 out of the way
    (``r1_retreat_<tag>``, the move, ``r1_return_<tag>``; see ``RETREAT_TURNS_DEG``).
    """
    dt = scene.motion.dt
    w = scene.weld
    vmax = arm.limits.max_speed
    amax = scene.motion.max_accel
    vtrans = vmax * scene.motion.transition_speed_fraction
    seam = seam_model(scene)
    spot = WeldSpot(position=w.spot, travel_yaw=w.travel_yaw)
    angles = TorchAngles(travel=w.travel_angle, work=w.work_angle, roll=w.torch_roll)
    notes: list[str] = []

    # --- weld arcs: constant travel speed with smooth ramps, seam point at the spot
    arcs: list[tuple[int, SeamFrames, np.ndarray]] = []
    for k in w.arcs:
        arc = seam.arc(k)
        length = resample_arclength(arc, s_query=np.array([0.0, 1e9])).length
        prof = weld_profile(length, w.speed, w.ramp, dt)
        frames = resample_arclength(arc, s_query=prof.s)
        arcs.append((k, frames, _flange2_targets(scene, work_frame_poses(spot, frames))))

    # --- r1: torch at the spot while welding, lifted along its axis before and after
    T_R1_T1 = torch_pose(spot, angles)
    T_weld1 = T_R1_T1 @ tf.inv(scene.T_E1_T1)
    lift_T = round_up(QUINTIC_PEAK_VEL * w.lift / scene.motion.approach_speed, dt)
    n_app = int(round(lift_T / dt)) + 1
    s_app = smoothstep5(np.linspace(0.0, 1.0, n_app))[0]
    T_app = T_R1_T1 @ tf.make(p=np.stack([np.zeros(n_app), np.zeros(n_app),
                                          -w.lift * (1.0 - s_app)], axis=-1))
    T_app = T_app @ tf.inv(scene.T_E1_T1)  # (n_app, 4, 4) flange poses, pre -> weld

    def probe(q1: np.ndarray, q2: np.ndarray) -> float:
        """Clearance along joint paths q1, q2 ((K, 6) or a single (6,) row held still)."""
        if clearance is None:
            return np.inf
        q1, q2 = np.atleast_2d(q1), np.atleast_2d(q2)
        K = max(len(q1), len(q2))
        rows = np.hstack([np.broadcast_to(q1, (K, 6)), np.broadcast_to(q2, (K, 6))])
        return clearance(rows[::CLEARANCE_STRIDE] if K > CLEARANCE_STRIDE else rows)

    # r1's branch must clear r2 at arc 1's start in one of r2's configurations there (which one
    # r2 takes is chosen below, against r1's choice)
    r2_first = arm.ik(arcs[0][2][0])
    q2_guesses = list(r2_first) if len(r2_first) else [np.zeros(6)]
    best1 = None
    starts1 = arm.ik(T_weld1)
    many1 = arm.track(T_app[::-1], starts1) if len(starts1) else None  # weld pose -> lifted
    for c in range(len(starts1)):
        res = many1.row(c)
        usable, _ = _track_score(arm, res, dt)
        if usable:
            clear = any(probe(res.q, q2) >= scene.limits.min_clearance for q2 in q2_guesses)
            score = (clear, _margin(arm, res.q))
            if best1 is None or score > best1[0]:
                best1 = (score, res.q[::-1])
    failure: PlanFailure | None = None
    if best1 is not None and not best1[0][0]:
        notes.append("no torch-robot branch keeps the clearance; taking the farthest from limits")
    if best1 is None:
        cause = "reach" if not arm.ik_branches(T_weld1)[1].any() else "joint_range"
        failure = PlanFailure(0.0, "approach", cause, "r1",
                              "the torch robot cannot hold the torch at the welding spot "
                              f"{np.round(w.spot * 1e3, 1).tolist()} mm with roll "
                              f"{np.rad2deg(w.torch_roll):.1f} deg")
        q1_app = np.zeros((n_app, 6))
    else:
        q1_app = best1[1]

    # --- r2: per arc, every start configuration whose track is continuous. The combination
    # of tracks is chosen as a whole (choose_tracks): weld tracks clear of the limit, arc 1's
    # slowest (ties within RATIO_RTOL: the wrist-flip pair), then the shortest joint-space
    # moves between the arcs and back home (Fig. 11's return to start), each probed at every
    # sample with the torch lifted, then arc 1's farthest from limits
    home1 = scene.home.get("r1") if scene.home.get("r1") is not None else q1_app[0]
    home2_given = scene.home.get("r2")
    vm12 = np.concatenate([vtrans, vtrans])
    am12 = np.concatenate([amax, amax])
    lifted = q1_app[0]
    move_limit = scene.limits.min_clearance + MOVE_CLEARANCE_RESERVE

    def path_ok(qa: np.ndarray, qb: np.ndarray) -> bool:
        """Whether the quintic joint move qa -> qb (12,) keeps move_limit at every sample."""
        path = joint_path(qa, qb, vm12, am12, dt)
        if path is None:
            return True
        for i in range(0, len(path), MOVE_PROBE_CHUNK):
            if clearance(path[i:i + MOVE_PROBE_CHUNK]) < move_limit:
                return False
        return True

    def r1_ends(kind: str) -> tuple[np.ndarray, np.ndarray]:
        return (home1 if kind == "start" else lifted), (home1 if kind == "home" else lifted)

    def move_key(kind: str, q2a: np.ndarray, q2b: np.ndarray) -> tuple:
        return kind, np.asarray(q2a, float).tobytes(), np.asarray(q2b, float).tobytes()

    plain_ok: dict[tuple, bool] = {}
    retreats: dict[tuple, np.ndarray] = {}

    def move_ok(kind: str, q2a: np.ndarray, q2b: np.ndarray) -> bool:
        """Whether the joint-space move of r2 q2a -> q2b (r1 lifted; from or to r1's home at the
        ends of the pass) keeps move_limit at every sample."""
        q1a, q1b = r1_ends(kind)
        ok = path_ok(np.concatenate([q1a, q2a]), np.concatenate([q1b, q2b]))
        plain_ok[move_key(kind, q2a, q2b)] = ok
        return ok

    retreat_poses: list[np.ndarray] | None = None

    def r1_retreat_poses() -> list[np.ndarray]:
        """Where r1 may wait while r2 moves: its home, then the lifted pose turned about r1's
        base axis, then the torch lifted further along its axis and straight up (world z) from
        the lifted pose (the IK solution nearest lifted); no two alike."""
        nonlocal retreat_poses
        if retreat_poses is None:
            poses = [np.asarray(home1, float)]
            lo, hi = arm.limits.lower[0], arm.limits.upper[0]
            for turn in RETREAT_TURNS_DEG:
                R = np.array(lifted, float)
                R[0] += np.deg2rad(turn)
                if lo <= R[0] <= hi:
                    poses.append(R)
            for extra in RETREAT_EXTRA:
                T_axis = T_R1_T1 @ tf.make(p=np.array([0.0, 0.0, -(w.lift + extra)]))
                T_up = tf.make(p=np.array([0.0, 0.0, extra])) @ T_R1_T1 @ \
                    tf.make(p=np.array([0.0, 0.0, -w.lift]))
                for T in (T_axis, T_up):
                    sols = arm.ik(T @ tf.inv(scene.T_E1_T1), q_ref=lifted)
                    if len(sols) and not any(np.allclose(sols[0], P) for P in poses):
                        poses.append(sols[0])
            retreat_poses = poses
        return retreat_poses

    def retreat_ok(kind: str, q2a: np.ndarray, q2b: np.ndarray) -> bool:
        """Whether r2's move q2a -> q2b keeps move_limit at every sample with r1 out of the
        way: r1 moves from its pose at the move's start to a retreat pose (r2 still), r2 moves,
        r1 moves on to its pose at the move's end (r2 still); each a quintic joint move."""
        q1a, q1b = r1_ends(kind)
        for R in r1_retreat_poses():
            if np.allclose(R, q1a) and np.allclose(R, q1b):
                continue  # r1 would not move: that is the plain move
            if path_ok(np.concatenate([R, q2a]), np.concatenate([R, q2b])) and \
                    path_ok(np.concatenate([q1a, q2a]), np.concatenate([R, q2a])) and \
                    path_ok(np.concatenate([R, q2b]), np.concatenate([q1b, q2b])):
                retreats[move_key(kind, q2a, q2b)] = R
                return True
        return False

    options: list[list[TrackOption]] = []
    for _, _, targets in arcs:
        opts = []
        starts = arm.ik(targets[0])
        many = arm.track(targets, starts) if len(starts) else None
        for c in range(len(starts)):
            res = many.row(c)
            usable, ratio = _track_score(arm, res, dt)
            if usable:
                blocked = probe(q1_app[-1], res.q) < scene.limits.min_clearance
                opts.append(TrackOption(res.q, bool(blocked), ratio, _margin(arm, res.q)))
        if not opts:
            break
        options.append(opts)
    tracks: list[np.ndarray] = []
    if len(options) == len(arcs) and best1 is not None:
        choice = choose_tracks(options, arm.weights, home2_given,
                               move_ok if clearance is not None else None,
                               alt_ok=retreat_ok if clearance is not None else None)
        tracks = [options[n][i].q for n, i in enumerate(choice.index)]
        if choice.alt:
            notes.append("some joint-space move of the part robot keeps the clearance only with "
                         "the torch robot out of the way (r1_retreat_* / r1_return_* segments)")
        if not choice.moves_clear:
            notes.append("no choice of part-robot branches keeps the clearance on every "
                         f"joint-space move ({choice.probed} probed); taking the shortest")
    if not tracks and failure is None:
        # find the first arc and time that fails, starting from the nearest-to-zero solution
        sols = arm.ik(arcs[0][2][0], q_ref=np.zeros(6))
        t_off = 0.0
        partial: list[tuple[int, np.ndarray]] = []  # (arc, r2 joints tracked up to the failure)
        for k, frames, targets in arcs:
            if len(sols) == 0:
                i, cause = 0, "reach" if not arm.ik_branches(targets[0])[1].any() else \
                    "joint_range"
            else:
                res = arm.track(targets, sols[0])
                bad = np.flatnonzero(~res.ok)
                if len(bad):
                    i = int(bad[0])
                    cause = "reach" if not arm.ik_branches(targets[i])[1].any() else "joint_range"
                else:
                    jump = np.flatnonzero(res.max_step > BRANCH_JUMP_FACTOR * vmax.max() * dt)
                    if not len(jump):
                        t_off += len(targets) * dt
                        partial.append((k, res.q))
                        continue
                    i = int(jump[0])
                    cause = _jump_cause(res, i)
                partial.append((k, res.q[:i]))
            failure = PlanFailure(
                t_off + i * dt, f"weld_arc{k}", cause, "r2",
                f"the part robot cannot bring seam {scene.seam_index} arc {k} at "
                f"s = {frames.s[i] * 1e3:.1f} mm to the spot downhand ({cause})")
            break
        if failure is None:
            failure = PlanFailure(0.0, "weld_arc1", "joint_speed", "r2",
                                  "every start configuration exceeds the joint speed limits")

    if failure is not None:
        log.warning("planning failed: %s", failure.detail)
        t, q, segments = np.zeros(1), np.zeros((1, 12)), []
        if failure.segment.startswith("weld_arc") and best1 is not None:
            # the welds as tracked from the first start up to the failure (weld time only)
            t, q, segments = _partial_welds(q1_app[-1], partial, dt)
        return PassPlan(t=t, q=q, segments=segments, weld_index=np.full(len(t), -1),
                        seam_p=np.zeros((0, 3)), seam_t=np.zeros((0, 3)), seam_n=np.zeros((0, 3)),
                        seam_time=np.zeros(0), T_R1_T1=T_R1_T1, torch_angles=angles, spot=spot,
                        failure=failure, notes=notes)

    tracks2 = tracks
    home2 = home2_given if home2_given is not None else tracks2[0][0]
    start = np.concatenate([home1, home2])
    b = _Builder(dt, start)

    def joint_move(name: str, target: np.ndarray) -> None:
        path = joint_path(b.last, target, vm12, am12, dt)
        if path is not None:
            b.add(name, path)

    def r2_move(name: str, tag: str, kind: str, q1b: np.ndarray, q2b: np.ndarray) -> None:
        """r2's joint-space move to q2b, r1 ending at q1b: together (plain), or, where only that
        clears (choose_tracks' alt), r1 to its retreat pose, r2's move, r1 on to q1b."""
        q2a = b.last[6:].copy()
        key = move_key(kind, q2a, q2b)
        R = retreats.get(key) if choice.alt and not plain_ok.get(key, True) else None
        if R is None:
            joint_move(name, np.concatenate([q1b, q2b]))
            return
        joint_move(f"r1_retreat_{tag}", np.concatenate([R, q2a]))
        joint_move(name, np.concatenate([R, q2b]))
        joint_move(f"r1_return_{tag}", np.concatenate([q1b, q2b]))

    if home2_given is not None:
        r2_move("move_to_start", "start", "start", q1_app[0], tracks2[0][0])
    else:
        joint_move("move_to_start", np.concatenate([q1_app[0], tracks2[0][0]]))
    seam_p, seam_t, seam_n, seam_time = [], [], [], []
    offset = 0
    for (k, frames, _), q2 in zip(arcs, tracks2):
        if k != arcs[0][0]:
            r2_move(f"return_before_arc{k}", f"before_arc{k}", "between", q1_app[0], q2[0])
        b.add(f"approach_arc{k}", np.hstack([q1_app, np.tile(q2[0], (len(q1_app), 1))]))
        widx = offset + np.arange(len(q2))
        i_start = b.n - 1
        b.add(f"weld_arc{k}", np.hstack([np.tile(q1_app[-1], (len(q2), 1)), q2]), welding=True,
              widx=widx)
        seam_p.append(frames.p)
        seam_t.append(frames.t)
        seam_n.append(frames.n)
        seam_time.append((i_start + np.arange(len(q2))) * dt)
        offset += len(q2)
        b.add(f"retract_arc{k}", np.hstack([q1_app[::-1], np.tile(q2[-1], (len(q1_app), 1))]))
    r2_move("return_home", "home", "home", home1, home2)
    t, q, widx = b.arrays()
    return PassPlan(t=t, q=q, segments=b.segments, weld_index=widx,
                    seam_p=np.concatenate(seam_p), seam_t=np.concatenate(seam_t),
                    seam_n=np.concatenate(seam_n), seam_time=np.concatenate(seam_time),
                    T_R1_T1=T_R1_T1, torch_angles=angles, spot=spot, failure=None, notes=notes)
