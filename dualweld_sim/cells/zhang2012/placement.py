"""Placement search of the two-robot cell: score a welding spot, travel yaw, torch roll and grip
by the planned checks (moved here from scripts/place_seam.py, which now calls it).

A :class:`Candidate` is one placement; :class:`Search` builds the cell once and scores candidates,
cheapest first: r1 reaches the spot; r2 reaches 48 samples of the seam; the planner
(``cells/zhang2012/planner.plan_pass`` with the MuJoCo clearance probe) plans the whole pass;
then the planned pass's clearances (every category, every ``every``-th sample), joint speed and
acceleration ratios and joint range margin. Score: a failed stage gives a negative score growing
with how far it got (r2: the share of seam samples reached; the planner: the share of the
welding time planned before it stopped); a planned pass scores its smallest clearance (capped
at 30 mm) plus a tenth of the robots' own clearances, minus penalties for speed or acceleration
ratios above 1. ``SearchOptions.retreats = False`` plans without r1's out-of-the-way moves
(quicker where nothing clears, but it loses the placements that pass only with one).
:func:`candidate_values` gives a candidate as the scene keys to write (rounded to 0.01 mm / deg,
what is verified). Units: m and rad inside; mm and deg only in the scene keys.
"""
from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from ... import transforms as tf
from ...checks.geometry import ClearanceProbe, evaluate_samples
from ...errors import InputError
from ...planning.downhand import WeldSpot, work_frame_poses
from ...seams.base import resample_arclength
from ...seams.from_scene import SceneSeam
from ...sim.environment import quat
from ...sim.simulate import joint_qpos_index
from .cell import JOINT_NAMES
from .planner import plan_pass, seam_model


def build_cell_model(sc):
    """The cell's MuJoCo model: (spec, compiled model) (pipeline.build_cell_model, for this
    cell; cells do not import the pipeline)."""
    from .cell import KIND

    cm = KIND.build_model(sc)
    return cm.spec, cm.model


@dataclasses.dataclass(frozen=True)
class SearchOptions:
    """The search space and scoring (mm, deg at this edge, as place_seam.py's options)."""

    spot_lo_mm: tuple[float, float, float] = (500.0, 100.0, -700.0)
    spot_hi_mm: tuple[float, float, float] = (1700.0, 1500.0, 500.0)
    fixed_grip: bool = False
    grip_xyz_mm: tuple[float, float, float] | None = None
    grip_rpy_deg: tuple[float, float, float] | None = None
    grip_range_deg: float = 180.0
    grip_slide_mm: tuple[float, float] = (0.0, 0.0)
    grip_steps: float = 0.0
    flip: bool = True
    vary_start: bool = True
    guided: bool = True
    every: int = 4
    clearance_reserve_mm: float = 1.0
    #: plan with r1's out-of-the-way moves (the planner's last resort, slow to probe when
    #: nothing clears; without them the placements that need one are lost)
    retreats: bool = True


#: clearance above which a candidate gains nothing more (m)
CLEAR_CAP = 0.030
#: samples of the seam checked for r2's reach before planning
REACH_SAMPLES = 48


@dataclasses.dataclass(frozen=True)
class Candidate:
    """One placement: spot (m, R1), yaw, roll, grip turn (rad), flip, start fraction, grip
    slide along the gripped section's axis (m)."""

    spot: np.ndarray
    yaw: float
    roll: float
    grip: float
    flip: int
    start: float
    slide: float = 0.0


@dataclasses.dataclass
class Result:
    cand: Candidate
    score: float
    stage: str
    clearance: float = float("nan")
    others: float = float("nan")
    speed: float = float("nan")
    accel: float = float("nan")
    margin: float = float("nan")
    closest: str = ""
    detail: str = ""


def wrap(a: float) -> float:
    return float((a + math.pi) % (2 * math.pi) - math.pi)


class Search:
    def __init__(self, sc, args: SearchOptions):
        if sc.parts is None and args.flip:
            # the bent pipe: flipping T2 end for end would put the bend through the gripper
            args = dataclasses.replace(args, flip=False)
        self.base = sc
        self.args = args
        self.arm1, self.arm2 = sc.arms  # r1 (torch) and r2 (part), each its own robot
        self.spec, self.model = build_cell_model(sc)
        self.qidx = joint_qpos_index(self.model, JOINT_NAMES)
        self.probe = ClearanceProbe(self.model, self.qidx)
        self.pipe_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "pipe")
        self.T_u_T2 = tf.inv(sc.T_T2_u)
        if args.grip_xyz_mm is not None or args.grip_rpy_deg is not None:
            self.T_u_T2 = tf.from_xyz_rpy(
                np.asarray(args.grip_xyz_mm if args.grip_xyz_mm is not None
                           else self.T_u_T2[:3, 3] * 1e3) * 1e-3,
                np.deg2rad(args.grip_rpy_deg if args.grip_rpy_deg is not None else [0, 0, 0]))
            sc = dataclasses.replace(sc, T_T2_u=tf.inv(self.T_u_T2))
            self.base = sc
            self.spec, self.model = build_cell_model(sc)
            self.qidx = joint_qpos_index(self.model, JOINT_NAMES)
            self.probe = ClearanceProbe(self.model, self.qidx)
            self.pipe_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "pipe")
        self.closed = bool(getattr(sc.seam, "closed", False))
        self._axis = self.grip_axis()
        self.grip_fit = None
        if sc.parts is not None:
            from .model import grip_section

            self._grip_section = grip_section
            self.meshes = list(sc.parts.meshes)
            self.grip_fit = None if sc.parts.grip_diameter is not None else \
                np.array(grip_section(self.meshes, self.T_u_T2))
        self._grip_ok: dict[tuple[int, int], bool] = {}
        self._seams: dict[int, object] = {}
        self.lo = np.asarray(args.spot_lo_mm) * 1e-3
        self.hi = np.asarray(args.spot_hi_mm) * 1e-3

    # ------------------------------------------------------------------ candidate -> scene
    def scene_candidate(self) -> Candidate:
        """The scene's own placement as a candidate: its spot, travel yaw, torch roll, its grip
        unturned (the search's grip, ``grip_xyz_mm`` / ``grip_rpy_deg`` if given), the loop's
        own start."""
        w = self.base.weld
        return Candidate(spot=np.asarray(w.spot, float), yaw=wrap(w.travel_yaw),
                         roll=wrap(w.torch_roll), grip=0.0, flip=0, start=0.0, slide=0.0)

    def grip_axis(self) -> np.ndarray:
        """The gripped section's axis in T2: T2's y axis for a mesh part (the jaws straddle the
        section whose axis runs along T2 y); for the bent pipe the axis of the straight extension
        T2 lies on (u's y axis for the start extension, x for the end one), whatever T2's
        orientation (the bent-pipe scenes grip the extension's end with T2 y along the bend
        axis, so turning about T2 y would swing the pipe out of the jaws)."""
        if self.base.parts is not None:
            return np.array([0.0, 1.0, 0.0])
        p = self.T_u_T2[:3, 3]
        R = self.base.pipe.bend_radius
        # distance of T2 from the start extension's line (x = R, z = 0) and the end one's
        d_start, d_end = math.hypot(p[0] - R, p[2]), math.hypot(p[1] - R, p[2])
        a_u = np.array([0.0, 1.0, 0.0]) if d_start <= d_end else np.array([1.0, 0.0, 0.0])
        return self.T_u_T2[:3, :3].T @ a_u

    def grip_pose(self, c: Candidate) -> np.ndarray:
        a = self._axis
        T = self.T_u_T2 @ tf.make(Rotation.from_rotvec(a * c.grip).as_matrix(), a * c.slide)
        if c.flip:
            T = T @ tf.make(tf.rot("z", math.pi))
        return T

    def grip_fits(self, c: Candidate) -> bool:
        """The jaws built for the scene's grip still fit the part's section at this grip."""
        if self.grip_fit is None:
            return True
        key = (int(round(math.degrees(c.grip) * 10)), c.flip, int(round(c.slide * 1e4)))
        if key not in self._grip_ok:
            try:
                fit = np.array(self._grip_section(self.meshes, self.grip_pose(c)))
                self._grip_ok[key] = bool(np.all(np.abs(fit - self.grip_fit) < 1e-3))
            except InputError:
                self._grip_ok[key] = False
        return self._grip_ok[key]

    def seam_for(self, start: float):
        if not self.closed:
            return self.base.seam
        key = int(round(start * 1000)) % 1000
        if key not in self._seams:
            s0 = self.base.seam
            # a start point key/1000 of the way round the loop's own parameter from its own
            # start (not the scene's start_near_mm, so a rerun draws the same seams)
            u0, u1 = s0.base.u_range
            p = s0.base.point(np.array([u0 + (key / 1000.0) * (u1 - u0)]))[0]
            self._seams[key] = SceneSeam(s0.base, True, s0.name, len(s0.pieces), start=p,
                                         reverse=s0.u_end < s0.u_start, kind=s0.kind)
        return self._seams[key]

    def scene_for(self, c: Candidate):
        sc = self.base
        weld = dataclasses.replace(sc.weld, spot=np.asarray(c.spot, float), travel_yaw=c.yaw,
                                   torch_roll=c.roll)
        kw = {"weld": weld, "T_T2_u": tf.inv(self.grip_pose(c))}
        if sc.seam is not None:
            kw["seam"] = self.seam_for(c.start)
        return dataclasses.replace(sc, **kw)

    def set_grip(self, c: Candidate) -> None:
        T = self.base.T_E2_T2 @ tf.inv(self.grip_pose(c))
        self.model.body_pos[self.pipe_id] = T[:3, 3]
        self.model.body_quat[self.pipe_id] = quat(T[:3, :3])

    # ------------------------------------------------------------------ scoring
    def evaluate(self, c: Candidate) -> Result:
        if not self.grip_fits(c):
            return Result(c, -5.0, "grip", detail="the jaws do not fit the part at this grip")
        sc = self.scene_for(c)
        arm, arm2 = self.arm1, self.arm2
        from ...planning.downhand import TorchAngles, torch_pose

        w = sc.weld
        spot = WeldSpot(position=w.spot, travel_yaw=w.travel_yaw)
        T1 = torch_pose(spot, TorchAngles(w.travel_angle, w.work_angle, w.torch_roll)) \
            @ tf.inv(sc.T_E1_T1)
        if not len(arm.ik(T1)):
            return Result(c, -4.0, "r1_reach", detail="the torch robot cannot hold the torch")
        seam = seam_model(sc)
        n_each = max(2, REACH_SAMPLES // len(w.arcs))
        lengths = [resample_arclength(seam.arc(k), s_query=np.array([0.0, 1e9])).length
                   for k in w.arcs]
        T_u = np.concatenate([work_frame_poses(spot, resample_arclength(
            seam.arc(k), s_query=np.linspace(0.0, 1.0, n_each) * L))
            for k, L in zip(w.arcs, lengths)])
        T2 = tf.inv(sc.T_R1_R2) @ T_u @ tf.inv(sc.T_T2_u) @ tf.inv(sc.T_E2_T2)
        q, reach = arm2.ik_branches(T2)
        ok = np.any(reach & arm2.in_range(q), axis=-1)
        if not ok.all():
            return Result(c, -3.0 + 0.9 * ok.mean(), "r2_reach",
                          detail=f"r2 reaches {ok.mean():.0%} of the seam samples")
        self.set_grip(c)
        plan = plan_pass(sc, arm, clearance=self.probe, arm2=arm2, retreats=self.args.retreats)
        if plan.failure is not None:
            # how much of the welding was planned: the failure's time counts welding only
            # (each arc length / speed plus one ramp time, planning.timing.weld_profile)
            f = plan.failure
            weld_s = sum(L / w.speed + w.ramp for L in lengths)
            done = min(max(f.time / weld_s, 0.0), 1.0) if weld_s > 0 else 0.0
            return Result(c, -2.0 + 0.9 * done, "plan",
                          detail=f"{f.segment}: {f.cause} at {f.time:.1f} s of welding")
        dt = sc.motion.dt
        qd = np.diff(plan.q, axis=0) / dt
        vmax = np.concatenate([arm.limits.max_speed, arm2.limits.max_speed])
        speed = float(np.max(np.abs(qd) / vmax))
        qdd = np.diff(plan.q, 2, axis=0) / dt ** 2
        accel = float(np.max(np.abs(qdd) / np.tile(sc.motion.max_accel, 2)))
        lo = np.concatenate([arm.limits.lower, arm2.limits.lower])
        hi = np.concatenate([arm.limits.upper, arm2.limits.upper])
        margin = float(np.min(np.minimum(plan.q - lo, hi - plan.q)))
        geo = evaluate_samples(self.model, self.qidx, plan.q, every=self.args.every)
        clear, where, others = np.inf, "", np.inf
        for cat, v in geo.clearance.items():
            i = int(np.argmin(v))
            if cat != "torch_pipe":
                others = min(others, float(v[i]))
            if v[i] < clear:
                clear = float(v[i])
                a, b = geo.closest[cat][i]
                where = f"{cat} {a} / {b} at {plan.t[i]:.1f} s"
        # the smallest clearance first; then (tie-break: the torch-to-part clearance in a
        # groove has a ceiling set by the groove angle) the robots' own clearances, capped
        score = min(clear, CLEAR_CAP) + 0.1 * min(others, 0.05) \
            - 0.05 * max(speed - 1.0, 0.0) - 0.05 * max(accel - 1.0, 0.0) \
            - (0.05 if margin < 0 else 0.0)
        return Result(c, score, "planned", clearance=clear, others=others, speed=speed,
                      accel=accel, margin=margin, closest=where)

    def passes(self, r: Result) -> bool:
        return (r.stage == "planned" and r.clearance >= self.base.limits.min_clearance
                + self.args.clearance_reserve_mm * 1e-3 and r.speed <= 1.0 and r.accel <= 1.0
                and r.margin >= 0)

    # ------------------------------------------------------------------ sampling
    def random(self, rng: np.random.Generator) -> Candidate:
        """A random candidate. Guided (default): the torch robot's flange (0.21 m from the tip,
        where the torch roll puts it) lies along the seam tangent (roll near 0 or 180 deg: the
        torch body then runs along the groove, clear of both surfaces) and points back towards
        r1's base within +-30 deg, which fixes the travel yaw from the spot; --unguided draws
        yaw and roll uniformly."""
        a = self.args
        spot = self.lo + rng.random(3) * (self.hi - self.lo)
        g = math.radians(a.grip_range_deg)
        grip = 0.0 if a.fixed_grip else float(rng.uniform(-g, g))
        if a.grip_steps and not a.fixed_grip:
            grip = round(grip / math.radians(a.grip_steps)) * math.radians(a.grip_steps)
        if a.guided:
            roll = float(rng.integers(0, 2)) * math.pi + float(rng.normal(0.0, math.radians(20)))
            az = math.atan2(spot[1], spot[0])           # from R1's base to the spot
            delta = float(rng.normal(0.0, math.radians(30)))
            # the flange sits at azimuth yaw + (pi - roll) in R1 (T_S_T1 = Rx(pi) Rz(roll))
            yaw = az + math.pi + delta - (math.pi - roll)
        else:
            yaw = float(rng.uniform(-math.pi, math.pi))
            roll = float(rng.uniform(-math.pi, math.pi))
        lo, hi = (x * 1e-3 for x in a.grip_slide_mm)
        return Candidate(spot=spot, yaw=wrap(yaw), roll=wrap(roll), grip=wrap(grip),
                         flip=int(rng.integers(0, 2)) if a.flip else 0,
                         start=float(rng.random()) if self.closed and a.vary_start else 0.0,
                         slide=float(rng.uniform(lo, hi)))

    def near(self, c: Candidate, rng: np.random.Generator, scale: float) -> Candidate:
        a = self.args
        spot = np.clip(c.spot + rng.normal(0, 0.08 * scale, 3), self.lo, self.hi)
        d = math.radians(25.0) * scale
        grip = c.grip if a.fixed_grip else wrap(c.grip + rng.normal(0, d))
        if a.grip_steps and not a.fixed_grip:
            grip = wrap(round(grip / math.radians(a.grip_steps)) * math.radians(a.grip_steps))
        flip = c.flip if (not a.flip or rng.random() > 0.1 * scale) else 1 - c.flip
        start = c.start
        if self.closed and a.vary_start:
            start = float((c.start + rng.normal(0, 0.06 * scale)) % 1.0)
        lo, hi = (x * 1e-3 for x in a.grip_slide_mm)
        slide = float(np.clip(c.slide + rng.normal(0, 0.01 * scale), lo, hi)) if hi > lo \
            else c.slide
        return Candidate(spot=spot, yaw=wrap(c.yaw + rng.normal(0, d)),
                         roll=wrap(c.roll + rng.normal(0, d)), grip=grip, flip=flip, start=start,
                         slide=slide)


def describe(r: Result) -> str:
    c = r.cand
    s = (f"score {r.score * 1e3:8.2f}  {r.stage:8s} spot {np.round(c.spot * 1e3, 0).tolist()} "
         f"yaw {math.degrees(c.yaw):7.1f} roll {math.degrees(c.roll):7.1f} grip "
         f"{math.degrees(c.grip):7.1f} flip {c.flip} start {c.start:.3f} slide "
         f"{c.slide * 1e3:.0f}")
    if r.stage == "planned":
        s += (f" | clearance {r.clearance * 1e3:.1f} mm ({r.closest}; robots "
              f"{r.others * 1e3:.1f} mm), speed {r.speed:.2f}, "
              f"accel {r.accel:.2f}, range margin {math.degrees(r.margin):.1f} deg")
    elif r.detail:
        s += f" | {r.detail}"
    return s


def grip_xyz_rpy(search: Search, c: Candidate) -> tuple[np.ndarray, np.ndarray]:
    """The candidate's grip as the scene's T2_in_u_xyz_mm, T2_in_u_rpy_deg."""
    T = search.grip_pose(c)
    import warnings

    with warnings.catch_warnings():   # gimbal lock (pitch +-90 deg) still recomposes exactly
        warnings.simplefilter("ignore")
        rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz", degrees=True)
    assert np.allclose(tf.from_xyz_rpy(T[:3, 3], np.deg2rad(rpy))[:3, :3], T[:3, :3], atol=1e-9)
    return T[:3, 3] * 1e3, rpy


def printed_scene(search: Search, c: Candidate):
    """The scene as the printed TOML lines give it (rounded to 0.01 mm / deg): what is verified,
    since a placement can sit next to a planner branch switch."""
    sc = search.scene_for(c)
    xyz, rpy = grip_xyz_rpy(search, c)
    T_u_T2 = tf.from_xyz_rpy(np.round(xyz, 2) * 1e-3, np.deg2rad(np.round(rpy, 2)))
    w = dataclasses.replace(sc.weld, spot=np.round(c.spot * 1e3, 2) * 1e-3,
                            travel_yaw=math.radians(round(math.degrees(c.yaw), 2)),
                            torch_roll=math.radians(round(math.degrees(c.roll), 2)))
    return dataclasses.replace(sc, weld=w, T_T2_u=tf.inv(T_u_T2))


def seam_start_in_part(search: Search, c: Candidate) -> np.ndarray:
    """Where the candidate's closed seam starts, in the part's frame (m): the scene's
    ``[seam] start_near_mm``."""
    p = search.seam_for(c.start).point(np.array([0.0]))[0]
    Tp = np.asarray(search.base.parts.T_u_part if search.base.parts is not None else np.eye(4))
    Ti = tf.inv(Tp)
    return Ti[:3, :3] @ p + Ti[:3, 3]


def toml_lines(search: Search, r: Result) -> str:
    c = r.cand
    xyz, rpy = grip_xyz_rpy(search, c)
    out = ["[workpiece]", f"T2_in_u_xyz_mm = {_fmt(xyz)}",
           f"T2_in_u_rpy_deg = {_fmt(rpy)}"]
    if search.closed:
        p_part = seam_start_in_part(search, c)
        out += ["[seam]", f"start_near_mm = {_fmt(p_part * 1e3)}"]
    out += ["[weld]", f"spot_mm = {_fmt(c.spot * 1e3)}",
            f"travel_yaw_deg = {math.degrees(c.yaw):.2f}",
            f"torch_roll_deg = {math.degrees(c.roll):.2f}"]
    return "\n".join(out)


def _fmt(v) -> str:
    return "[" + ", ".join(f"{float(x):.2f}" for x in v) + "]"


def candidate_values(search: Search, c: Candidate) -> dict[str, object]:
    """The candidate as dotted scene keys (mm, deg, rounded to 0.01 as printed_scene)."""
    xyz, rpy = grip_xyz_rpy(search, c)
    out: dict[str, object] = {
        "workpiece.T2_in_u_xyz_mm": [round(float(x), 2) + 0.0 for x in xyz],
        "workpiece.T2_in_u_rpy_deg": [round(float(x), 2) + 0.0 for x in rpy],
        "weld.spot_mm": [round(float(x) * 1e3, 2) + 0.0 for x in c.spot],
        "weld.travel_yaw_deg": round(math.degrees(c.yaw), 2) + 0.0,
        "weld.torch_roll_deg": round(math.degrees(c.roll), 2) + 0.0,
    }
    if search.closed:
        p_part = seam_start_in_part(search, c)
        out["seam.start_near_mm"] = [round(float(x) * 1e3, 2) + 0.0 for x in p_part]
    return out
