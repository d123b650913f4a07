"""A model of the controller executing a program read back (``program.readback``): the joint
trajectory it would produce, sampled every dt.

* Moves run in order; in a MultiMove program the moves with the same \\ID start and end
  together, each task on its own path at the same time fraction.
* Joint moves (MoveAbsJ, PTP) move every axis on the straight joint-space line with one
  time-synchronized jerk-limited profile (ruckig, ``planning.timing.line_profile``) lasting
  ``\\T`` (RAPID) or the shortest time the machine's axis speeds, accelerations and jerks,
  scaled by ``$VEL_AXIS`` / ``$ACC_AXIS`` percent, allow (KRL).
* Cartesian moves are straight lines or circles (through the via point) in the move's frame;
  the orientation is slerped between the ends (on a circle relative to the path frame turning
  with it). Each move lasts the longest of its tasks' path length / TCP speed and orientation
  angle / orientation speed. Moves between two stop points make one run whose time law ramps
  the speed up and down at the programmed path acceleration (PathAccLim, $ACC.CP), C2.
  At a fly-by point (zN, z0 = 0.3 mm; C_DIS with $APO.CDIS mm) the path blends into the next
  move's: from where the move is the zone radius short of the target (in its path time) to as
  far into the next move, the commanded pose goes from the one move's path, extended beyond its
  target, to the other's with a C2 smooth step (positions linearly, orientations on the
  geodesic); the two meet at the target, so the blend passes it and stays within the zone.
* A move's ``dwell_after`` (seamdata ign_move_delay / fill_time, KRL WAIT SEC with the arc
  on) holds the robots at its stop point, welding, for that time.
* Joints: each sample's TCP pose is solved on the configuration its move's target names
  (``program.cells``); at each target the reached configuration is compared with the one it
  names (ConfL \\On: a different one stops a real controller).

Positions m, angles rad, times s.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .. import transforms as tf
from ..planning.timing import QUINTIC_PEAK_VEL, line_profile, weld_profile
from ..scenefile.envelope import DEFAULT_JERK_RISE_S
from .conf import quadrant
from .readback import ReadMove, ReadProgram, fail


@dataclass
class Timeline:
    """The controller's trajectory: t (N,) s, q (N, n) rad, weld (N,) arc on, run (N,) the
    index of the weld run (-1 when not welding), torch (N, 4, 4) the commanded torch pose in
    the work object, target joints at every move end [(where, q (n,))], configuration issues
    and samples whose pose no solution of the named configuration reaches."""

    t: np.ndarray
    q: np.ndarray
    weld: np.ndarray
    run: np.ndarray
    torch: np.ndarray
    targets: list = field(default_factory=list)
    issues: list = field(default_factory=list)
    unreached: int = 0


def _circle(pa, pv, pb):
    """(centre, unit normal, radius, e1, e2, total angle) of the circle through three points."""
    u, v = pv - pa, pb - pa
    w = np.cross(u, v)
    ww = float(w @ w)
    if ww < 1e-24:
        return None
    c = pa + (np.cross(w, u) * float(v @ v) + np.cross(v, w) * float(u @ u)) / (2.0 * ww)
    n = w / np.sqrt(ww)
    r = float(np.linalg.norm(pa - c))
    e1 = (pa - c) / r
    e2 = np.cross(n, e1)
    d = pb - c
    ang = float(np.mod(np.arctan2(d @ e2, d @ e1), 2 * np.pi))
    return c, n, r, e1, e2, ang


@dataclass(frozen=True)
class _Path:
    """One task's geometric path of a Cartesian move: from T0 to T1 (4, 4), through via."""

    T0: np.ndarray
    T1: np.ndarray
    via: np.ndarray | None

    def __post_init__(self):
        circ = None
        if self.via is not None:
            circ = _circle(self.T0[:3, 3], self.via[:3, 3], self.T1[:3, 3])
        object.__setattr__(self, "circ", circ)

    @property
    def length(self) -> float:
        if self.circ is not None:
            return self.circ[2] * self.circ[5]
        return float(np.linalg.norm(self.T1[:3, 3] - self.T0[:3, 3]))

    @property
    def turn(self) -> float:
        return float(tf.rotation_angle(self.T0[:3, :3].T @ self.T1[:3, :3]))

    def at(self, lam: np.ndarray) -> np.ndarray:
        """Poses (K, 4, 4) at path fractions lam (K,): the orientation R0 exp(lam w) with
        w = log(R0^T R1) (the slerp), on a circle relative to the path frame."""
        lam = np.asarray(lam, dtype=float)
        out = np.tile(np.eye(4), (len(lam), 1, 1))
        R0 = self.T0[:3, :3]
        if self.circ is None:
            out[:, :3, 3] = self.T0[:3, 3] + lam[:, None] * (self.T1[:3, 3] - self.T0[:3, 3])
            w = Rotation.from_matrix(R0.T @ self.T1[:3, :3]).as_rotvec()
            out[:, :3, :3] = R0 @ _exp(lam[:, None] * w)
            return out
        c, n, r, e1, e2, ang = self.circ
        phi = lam * ang
        out[:, :3, 3] = c + r * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
        back = _exp((-ang * n)[None])[0] @ self.T1[:3, :3]
        w = Rotation.from_matrix(R0.T @ back).as_rotvec()
        out[:, :3, :3] = _exp(phi[:, None] * n) @ R0 @ _exp(lam[:, None] * w)
        return out


def _blend(A: np.ndarray, B: np.ndarray, sg: np.ndarray) -> np.ndarray:
    """Poses (K, 4, 4) (or axes (K, k)) from A (sg = 0) to B (sg = 1): positions and axes
    linearly, orientations on the geodesic."""
    if A.ndim == 2:
        return A + sg[:, None] * (B - A)
    out = A.copy()
    out[:, :3, 3] = A[:, :3, 3] + sg[:, None] * (B[:, :3, 3] - A[:, :3, 3])
    w = Rotation.from_matrix(np.swapaxes(A[:, :3, :3], -1, -2) @ B[:, :3, :3]).as_rotvec()
    out[:, :3, :3] = A[:, :3, :3] @ _exp(sg[:, None] * w)
    return out


def _exp(W: np.ndarray) -> np.ndarray:
    """Rotation matrices (K, 3, 3) of rotation vectors W (K, 3) rad (Rodrigues)."""
    th = np.linalg.norm(W, axis=1)
    k = W / np.where(th > 1e-300, th, 1.0)[:, None]
    K = np.zeros((len(W), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s, c1 = np.sin(th)[:, None, None], (1.0 - np.cos(th))[:, None, None]
    return np.eye(3) + s * K + c1 * (K @ K)


def _steps(prog: ReadProgram) -> list[tuple[ReadMove, ...]]:
    """The program's moves as steps, one move per task each (synchronized by \\ID order)."""
    lists = [t.moves for t in prog.tasks]
    n = len(lists[0])
    for t, ms in zip(prog.tasks[1:], lists[1:]):
        if len(ms) != n:
            raise fail(t.file, f"{len(ms)} moves, {prog.tasks[0].file} has {n}: the tasks "
                       "move together, move for move")
    return list(zip(*lists))


def _check_conf(where: str, robot: str, q6: np.ndarray, tgt, issues: list) -> None:
    bad = [f"axis {k + 1} in quadrant {int(quadrant(q6[k]))}, named {v}"
           for k, v in tgt.quadrants.items() if int(quadrant(q6[k])) != v]
    bad += [f"axis {k + 1} {'negative' if q6[k] < 0 else 'positive'}"
            for k, v in tgt.negative.items() if bool(q6[k] < 0) != v]
    if bad:
        issues.append(f"{where}: {robot} reaches another configuration than its target names "
                      f"({'; '.join(bad)})")


class _Machine:
    """Runs the steps of one program on one cell's kinematics."""

    def __init__(self, prog: ReadProgram, kin, dt: float, vmax: np.ndarray, amax: np.ndarray,
                 jmax: np.ndarray):
        self.prog, self.kin, self.dt = prog, kin, dt
        self.vmax, self.amax, self.jmax = vmax, amax, jmax
        self.two = kin.kind == "two_robot"
        self.q_list: list[np.ndarray] = []
        self.weld: list[np.ndarray] = []
        self.torch: list[np.ndarray] = []
        self.tl = Timeline(np.zeros(0), np.zeros((0, 0)), np.zeros(0, bool), np.zeros(0, int),
                           np.zeros((0, 4, 4)))

    # -- joints of a step's targets
    def joint_target(self, step: tuple[ReadMove, ...], q: np.ndarray) -> np.ndarray:
        m = step[0]
        if self.two:
            return np.concatenate([m.to.joints, step[1].to.joints])
        k = self.kin.n_axes
        ext = m.to.ext
        if len(ext) < k:
            raise fail(m.where, f"the target names {len(ext)} positioner axes, STN1 has {k}")
        return np.concatenate([m.to.joints, ext[:k]])

    def emit(self, q: np.ndarray, weld: bool, torch: np.ndarray) -> None:
        self.q_list.append(q)
        self.weld.append(np.full(len(q), weld))
        self.torch.append(torch)

    def joint_step(self, step, q: np.ndarray) -> np.ndarray:
        target = self.joint_target(step, q)
        m = step[0]
        if not self.q_list:   # the first move: where the robots are taken to be
            self.emit(target[None], False, self.kin.torch_in_wobj(target[None]))
            return target
        if np.max(np.abs(target - q)) < 1e-12:
            return target
        if m.time is not None:
            T = max(mm.time or 0.0 for mm in step)
            prof = line_profile(target - q, self.vmax, self.amax, self.jmax, self.dt,
                                min_duration=max(T - 1e-9, 0.0))
        else:
            v_ax, a_ax, v_ex, a_ex = m.axis_percent
            k = len(q) - 6
            vp = np.concatenate([v_ax, v_ex[:k]]) / 100.0
            ap = np.concatenate([a_ax, a_ex[:k]]) / 100.0
            prof = line_profile(target - q, self.vmax * vp, self.amax * ap, self.jmax * ap,
                                self.dt)
        qs = q + prof.s[1:, None] * (target - q)
        qs[-1] = target
        self.emit(qs, False, self.kin.torch_in_wobj(qs))
        return target

    def cart_run(self, run: list, q: np.ndarray, cmd: dict) -> np.ndarray:
        """A run of Cartesian steps (each a tuple of moves), from joints q and the commanded
        poses ``cmd`` (torch, carrier, ext)."""
        kin = self.kin
        plans = []
        for step in run:
            m = step[0]
            tp = _Path(cmd["torch"], m.to.pose, None if m.via is None else m.via.pose)
            d = max(tp.length / m.speed, tp.turn / m.v_ori)
            cp = None
            if self.two:
                m2 = step[1]
                if m2.kind == "joint":
                    raise fail(m2.where, "a joint move where the other task moves linearly")
                cp = _Path(cmd["carrier"], m2.to.pose, None if m2.via is None else m2.via.pose)
                d = max(d, cp.length / m2.speed, cp.turn / m2.v_ori)
                ext1 = None
            else:
                ext1 = m.to.ext[:kin.n_axes]
            plans.append((step, tp, cp, cmd["ext"], ext1, d))
            cmd["torch"] = m.to.pose
            if cp is not None:
                cmd["carrier"] = step[1].to.pose
            if ext1 is not None:
                cmd["ext"] = ext1
        D = sum(p[5] for p in plans)
        task = self.prog.tasks[0]
        v_run = max(s[0].speed for s in run)
        if D <= 0.0:
            return q
        ramp = QUINTIC_PEAK_VEL * v_run / task.path_accel if np.isfinite(task.path_accel) \
            else 0.0
        prof = weld_profile(D, 1.0, ramp, self.dt)
        u = prof.s[1:]
        edges = np.cumsum([0.0] + [p[5] for p in plans])
        which = np.clip(np.searchsorted(edges, u, side="left") - 1, 0, len(plans) - 1)
        # the zone blends of the fly-by points: half-width (in u, s at the programmed speed) of
        # the window around each inner edge: the time the move takes to cover its zone radius
        tau = np.zeros(len(plans) + 1)
        for k in range(len(plans) - 1):
            step, tp, cp, _, _, d = plans[k]
            length = max(tp.length, cp.length if cp is not None else 0.0)
            if step[0].zone > 0.0 and length > 0.0 and d > 0.0:
                tau[k + 1] = min(step[0].zone / length * d, 0.5 * d, 0.5 * plans[k + 1][5])

        def poses(k: int, uu: np.ndarray):
            """Move k's commanded torch, carrier and axes at u (its path extended beyond its
            ends, for the blends)."""
            step, tp, cp, ext0, ext1, d = plans[k]
            lam = (uu - edges[k]) / d if d > 0 else np.ones(len(uu))
            return (tp.at(lam), None if cp is None else cp.at(lam),
                    None if ext1 is None else ext0 + lam[:, None] * (ext1 - ext0))

        def blended(k: int, uu: np.ndarray):
            """Move k's commanded poses at its samples u, blended with its neighbours' inside
            the zones (a C2 smooth step between the two moves' extended paths, which meet at
            the fly-by target)."""
            out = list(poses(k, uu))
            for edge, other in ((k + 1, k + 1), (k, k - 1)):
                h = tau[edge]
                if h <= 0.0 or other < 0 or other >= len(plans):
                    continue
                w = np.flatnonzero(np.abs(uu - edges[edge]) < h)
                if not len(w):
                    continue
                sg = (uu[w] - (edges[edge] - h)) / (2.0 * h)
                sg = sg ** 3 * (10.0 - 15.0 * sg + 6.0 * sg ** 2)
                mine = poses(k, uu[w])
                theirs = poses(other, uu[w])
                a, b = (mine, theirs) if other > k else (theirs, mine)
                for j in range(3):
                    if out[j] is not None:
                        out[j][w] = _blend(a[j], b[j], sg)
            return out

        for k, (step, tp, cp, ext0, ext1, d) in enumerate(plans):
            sel = which == k
            T_rel, C_rel, axes = blended(k, u[sel])
            # the target itself, for the configuration
            T_rel = np.concatenate([T_rel, tp.at(np.ones(1))])
            if C_rel is not None:
                C_rel = np.concatenate([C_rel, cp.at(np.ones(1))])
            if axes is not None:
                axes = np.concatenate([axes, ext1[None]])
            m = step[0]
            if self.two:
                q2, ok2 = kin.solve_carrier(C_rel, step[1].to.bits, q[6:12])
                q1, ok1 = kin.solve_torch(T_rel, q2, m.to.bits, q[:6])
                qs = np.hstack([q1, q2])
                ok = ok1 & ok2
                _check_conf(step[1].where, "the part robot", q2[-1], step[1].to,
                            self.tl.issues)
            else:
                q1, ok = kin.solve_torch(T_rel, axes, m.to.bits, q[:6])
                qs = np.hstack([q1, axes])
            if not ok[-1]:
                self.tl.issues.append(f"{m.where}: the configuration the target names does "
                                      "not reach it")
            _check_conf(m.where, "the torch robot", qs[-1, :6], m.to, self.tl.issues)
            self.tl.unreached += int(np.sum(~ok[:-1]))
            self.tl.targets.append((m.where, qs[-1]))
            if sel.any():
                self.emit(qs[:-1], m.weld, T_rel[:-1])
            q = qs[-1]
        dwell = run[-1][0].dwell_after
        if dwell > 0.0:   # at rest on the stop point, the arc on (start / crater dwell)
            n = int(round(dwell / self.dt))
            self.emit(np.tile(q, (n, 1)), True, np.tile(self.torch[-1][-1:], (n, 1, 1)))
        return q

    def run(self) -> Timeline:
        kin = self.kin
        steps = _steps(self.prog)
        if not steps or steps[0][0].kind != "joint":
            raise fail(self.prog.tasks[0].moves[0].where if steps else self.prog.tasks[0].file,
                       "the program starts with a joint move (MoveAbsJ / PTP) to where the "
                       "robots are")
        q = None
        cmd: dict = {}
        i = 0
        while i < len(steps):
            step = steps[i]
            kinds = {m.kind for m in step}
            if "joint" in kinds:
                if kinds != {"joint"}:
                    raise fail(step[-1].where, "a joint move where the other task moves "
                               "linearly")
                q = self.joint_step(step, q if q is not None else np.zeros(0))
                self.tl.targets.append((step[0].where, q))
                cmd = {"torch": kin.torch_in_wobj(q[None])[0],
                       "carrier": None if kin.carrier_pose(q[None]) is None
                       else kin.carrier_pose(q[None])[0],
                       "ext": q[6:] if kin.carrier == "axes" else None}
                i += 1
                continue
            j = i
            while j < len(steps) and steps[j][0].kind != "joint":
                j += 1
                if steps[j - 1][0].stop:
                    break
            q = self.cart_run(steps[i:j], q, cmd)
            i = j
        qq = np.concatenate(self.q_list)
        weld = np.concatenate(self.weld)
        runs = np.full(len(qq), -1)
        start = np.flatnonzero(weld & ~np.concatenate([[False], weld[:-1]]))
        for r, s in enumerate(start):
            e = s
            while e < len(weld) and weld[e]:
                e += 1
            runs[s:e] = r
        self.tl.t = np.arange(len(qq)) * self.dt
        self.tl.q, self.tl.weld, self.tl.run = qq, weld, runs
        self.tl.torch = np.concatenate(self.torch)
        return self.tl


def check_frames(prog: ReadProgram, kin) -> None:
    """The program's tools and work object are the cell's (ProgramError naming the file)."""
    def near(A, B) -> bool:
        return bool(np.linalg.norm(A[:3, 3] - B[:3, 3]) < 1e-6
                    and tf.rotation_angle(A[:3, :3].T @ B[:3, :3]) < 1e-6)

    t0 = prog.tasks[0]
    if not near(t0.tool, kin.torch_tool):
        raise fail(t0.file, "the torch's tool data is not the cell's torch")
    if not near(t0.wobj_uframe, kin.wobj_uframe):
        raise fail(t0.file, "the work object's user frame is not the cell's work frame")
    if kin.kind == "two_robot":
        if len(prog.tasks) != 2:
            raise fail(t0.file, f"the two-robot cell needs two tasks, found {len(prog.tasks)}")
        if not near(prog.tasks[1].tool, kin.carrier_tool):
            raise fail(prog.tasks[1].file, "the part robot's tool data is not the work frame "
                       "in its flange")
    elif len(prog.tasks) != 1:
        raise fail(prog.tasks[1].file, "the robot + positioner cell has one task")


def run_program(prog: ReadProgram, kin, dt: float, vmax: np.ndarray, amax: np.ndarray,
                jmax: np.ndarray | None = None) -> Timeline:
    """The controller's trajectory of ``prog`` on the cell ``kin`` (program.cells), sampled
    every dt (s); vmax, amax, jmax (n,) the machine's axis limits (rad/s, rad/s^2, rad/s^3;
    jmax default: amax / ``DEFAULT_JERK_RISE_S``, the scenes' default)."""
    check_frames(prog, kin)
    amax = np.asarray(amax, float)
    jmax = amax / DEFAULT_JERK_RISE_S if jmax is None else np.asarray(jmax, float)
    return _Machine(prog, kin, dt, np.asarray(vmax, float), amax, jmax).run()
