"""The scene quantities the pass's steps read, resolved once (``PassContext``).

All poses in R1 (world), metres, radians; times in s.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .... import transforms as tf
from ....errors import InputError
from ....robots.arm import Arm
from ..scene import ZhangScene as Scene
from ....seams.base import SeamFrames, resample_arclength
from ....seams.mitre import MitreOvalSeam
from ....planning.downhand import TorchAngles, WeldSpot, torch_frames, torch_pose, \
    work_frame_poses
from ....planning.weave import lateral_in_seam_frame
from ....planning.timing import weld_profile


@dataclass(frozen=True)
class WeldArc:
    """Weld arc k of the seam, resampled for the weld profile: frames in work_frame (m) and
    r2's flange targets (n, 4, 4) in R2, one per sample; the start and crater dwell (s) of its
    schedule (``[schedule]``, segment ``weld_arc<k>``); with ``[weave]``, frames.p is the woven
    path: the seam point + weave[:, 1] m * lateral (n, 3) (unit, work_frame) + weave[:, 0] m * the
    seam tangent, t and n the seam's."""

    k: int
    frames: SeamFrames
    targets: np.ndarray
    start_dwell: float = 0.0
    crater_dwell: float = 0.0
    #: (n, 2) m: the weave's offset along the seam (x, along frames.t) and across it (y, along
    #: ``lateral``) of each sample
    weave: np.ndarray | None = None
    lateral: np.ndarray | None = None
    #: with [weld.angle_table]: the torch frame in the seam frame (n, 4, 4) and the torch tip
    #: in R1 (n, 4, 4) per sample, the table's angles at the sample's arc length; None: the
    #: constant [weld] angles (the torch held still at the spot)
    T_S_T1: np.ndarray | None = None
    T_R1_T1: np.ndarray | None = None
    table_angles: tuple[np.ndarray, np.ndarray] | None = None

    def tip_at(self, i: int, ctx: "PassContext") -> np.ndarray:
        """The torch tip pose (4, 4) in R1 at weld sample i (the constant one without a
        table)."""
        return ctx.T_R1_T1 if self.T_R1_T1 is None else self.T_R1_T1[i]


@dataclass(frozen=True)
class PassContext:
    """What the steps of ``plan_pass`` need of the scene and the arm.

    dt s; approach_speed m/s (the torch tip's, lowering and lifting); vmax (6,) rad/s (the
    arms' joint speed limits, the larger per joint); vm12, am12, jm12 (12,) rad/s, rad/s^2,
    rad/s^3 the limits of a joint-space move of both robots; min_clearance m; lift m; T_R1_T1,
    T_weld1 (4, 4) the torch tip at the [weld] angles and r1's flange at arc 1's start, T_E1_T1
    flange -> tip, T_app (n_app, 4, 4) r1's flange from lifted to arc 1's start
    (``lift_path``, evenly in the path parameter), all in R1; the lifted pose holds the [weld]
    angles; home1, home2 (6,) rad or
    None as the scene gives them; arcs the weld arcs in the order welded.
    """

    dt: float
    approach_speed: float
    vmax: np.ndarray
    vm12: np.ndarray
    am12: np.ndarray
    jm12: np.ndarray
    min_clearance: float
    spot: WeldSpot
    angles: TorchAngles
    lift: float
    T_R1_T1: np.ndarray
    T_E1_T1: np.ndarray
    T_weld1: np.ndarray
    T_app: np.ndarray
    home1: np.ndarray | None
    home2: np.ndarray | None
    arcs: tuple[WeldArc, ...]
    #: the scene's [weave] (planning.weave.WeaveSpec) or None
    weave: object = None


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


def weld_arcs(scene: Scene, spot: WeldSpot, dt: float) -> tuple[WeldArc, ...]:
    """The scene's weld arcs at constant travel speed (the arc's schedule's, else [weld]'s)
    with smooth ramps, sampled every dt (s), with r2's flange targets that put each seam point
    at the spot, normal up."""
    w = scene.weld
    seam = seam_model(scene)
    known = {f"weld_arc{k}" for k in w.arcs}
    unknown = sorted(set(scene.schedule.segments) - known)
    if unknown:
        raise InputError(f"{scene.path.name}: [[schedule.segments]] segment {unknown[0]!r} is "
                         f"not a weld segment of this pass (its weld segments: "
                         f"{', '.join(sorted(known))})")
    pieces = [seam.arc(k) for k in w.arcs]
    lengths = [resample_arclength(a, s_query=np.array([0.0, 1e9])).length for a in pieces]
    arcs, s_off = [], 0.0
    for k, arc, length in zip(w.arcs, pieces, lengths):
        sch = scene.schedule.for_segment(f"weld_arc{k}")
        speed = sch.speed if sch.speed is not None else w.speed
        prof = weld_profile(length, speed, w.ramp, dt)
        frames = resample_arclength(arc, s_query=prof.s)
        T_S = work = travel = None
        if w.angle_table is not None:  # the table's angles at the arc length along the seam
            work, travel = w.angle_table.angles(s_off + frames.s, float(sum(lengths)))
            T_S = torch_frames(work, travel, w.torch_roll)
        y = lat = None
        if w.weave is not None or any(w.offset):
            frames, y, lat = _woven(scene, frames, speed, T_S)
        arcs.append(WeldArc(k, frames, _flange2_targets(scene, work_frame_poses(spot, frames)),
                            start_dwell=sch.start_dwell, crater_dwell=sch.crater_dwell,
                            weave=y, lateral=lat, T_S_T1=T_S,
                            T_R1_T1=None if T_S is None else spot.pose() @ T_S,
                            table_angles=None if T_S is None else (work, travel)))
        s_off += length
    return tuple(arcs)


def _woven(scene: Scene, frames: SeamFrames, speed: float, T_S_T1: np.ndarray | None = None
           ) -> tuple[SeamFrames, np.ndarray, np.ndarray]:
    """The seam frames with the scene's weave and the pass's offset (``weld.offset``: lateral
    along the weave's direction, vertical along the normal) added to their points (tangent and
    normal kept: downhand holds for the seam), the weave's offsets (n, 2) m (along the seam
    tangent x, across y; zero without a weave) and the across direction (n, 3): across the
    groove in the plane the torch's work angle leaves free (per sample with an angle table,
    T_S_T1 (n, 4, 4))."""
    w = scene.weld
    x = y = np.zeros(len(frames.s))
    if w.weave is not None:
        try:
            weave = w.weave.at_speed(speed)
        except ValueError as exc:
            raise InputError(f"{scene.path.name}: [weave] {exc}") from None
        x, y = weave.offsets(frames.s - frames.s[0])
    if T_S_T1 is None:
        T_S_T1 = TorchAngles(travel=w.travel_angle, work=w.work_angle,
                             roll=w.torch_roll).T_S_T1()
    R = frames.rotations()
    lat = np.einsum("nij,nj->ni", R, np.broadcast_to(lateral_in_seam_frame(T_S_T1), (len(R), 3)))
    lateral, vertical = w.offset
    # the woven point: across the groove, and for triangle / circle along the seam's tangent;
    # the weave's x goes with the lateral offset in ``lateral`` as x t + y lat (Plan.seam_weave)
    p = frames.p + (y + lateral)[:, None] * lat + x[:, None] * frames.t + vertical * frames.n
    return SeamFrames(s=frames.s, p=p, t=frames.t, n=frames.n), np.stack([x, y], -1), lat


#: the torch's approach and retract paths are given (and IK-tracked for their timing) at this
#: spacing (m) along the lift, at least LIFT_PATH_MIN samples
LIFT_PATH_SPACING = 1e-3
LIFT_PATH_MIN = 21


def lift_sigma(lift: float) -> np.ndarray:
    """The path parameter (K,) in [0, 1], evenly spaced, of a lift of ``lift`` m."""
    return np.linspace(0.0, 1.0, max(LIFT_PATH_MIN, int(np.ceil(lift / LIFT_PATH_SPACING)) + 1))


def lift_path(T_lift_T1: np.ndarray, T_spot_T1: np.ndarray, lift: float, T_E1_T1: np.ndarray,
              sigma: np.ndarray) -> np.ndarray:
    """r1's flange poses (K, 4, 4) in R1 at path parameters sigma (K,) in [0, 1] of the torch
    lowered from ``lift`` (m) above the spot along the axis of T_lift_T1 (the torch tip at the
    spot at the lifted attitude, 4 x 4 in R1) down to T_spot_T1 (the tip at the spot at the
    weld's attitude): the tip on the straight line, its attitude turned from the one to the
    other by slerp (the same attitude throughout without an angle table)."""
    sigma = np.asarray(sigma, float)
    p_top = (T_lift_T1 @ np.array([0.0, 0.0, -lift, 1.0]))[:3]
    p = p_top + sigma[:, None] * (T_spot_T1[:3, 3] - p_top)
    T = np.tile(np.eye(4), (len(sigma), 1, 1))
    if np.allclose(T_lift_T1[:3, :3], T_spot_T1[:3, :3], atol=1e-15, rtol=0):
        T[:, :3, :3] = T_spot_T1[:3, :3]
    else:
        from scipy.spatial.transform import Rotation, Slerp

        slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([T_lift_T1[:3, :3],
                                                                 T_spot_T1[:3, :3]])))
        T[:, :3, :3] = slerp(sigma).as_matrix()
    T[:, :3, 3] = p
    return T @ tf.inv(T_E1_T1)


def pass_context(scene: Scene, arm: Arm, arm2: Arm | None = None) -> PassContext:
    """Resolve ``scene`` for r1 = ``arm`` (the torch) and r2 = ``arm2`` (the part; default
    another ``arm``). ``vmax`` is the larger of the two robots' speed limits per joint."""
    dt = scene.motion.dt
    w = scene.weld
    arm2 = arm if arm2 is None else arm2
    vmax = np.maximum(arm.limits.max_speed, arm2.limits.max_speed)
    amax = scene.motion.max_accel
    frac = scene.motion.transition_speed_fraction
    spot = WeldSpot(position=w.spot, travel_yaw=w.travel_yaw)
    angles = TorchAngles(travel=w.travel_angle, work=w.work_angle, roll=w.torch_roll)
    arcs = weld_arcs(scene, spot, dt)
    T_R1_T1 = torch_pose(spot, angles)
    T_app = lift_path(T_R1_T1, arcs[0].T_R1_T1[0] if arcs[0].T_R1_T1 is not None
                      else T_R1_T1, w.lift, scene.T_E1_T1, lift_sigma(w.lift))
    return PassContext(
        dt=dt, approach_speed=scene.motion.approach_speed, vmax=vmax,
        vm12=np.concatenate([arm.limits.max_speed * frac,
                                               arm2.limits.max_speed * frac]),
        am12=np.concatenate([amax, amax]),
        jm12=np.concatenate([scene.motion.max_jerk, scene.motion.max_jerk]),
        min_clearance=scene.limits.min_clearance,
        spot=spot, angles=angles, lift=w.lift,
        T_R1_T1=T_R1_T1, T_E1_T1=scene.T_E1_T1, T_weld1=T_app[-1],
        T_app=T_app, home1=scene.home.get("r1"),
        home2=scene.home.get("r2"), arcs=arcs, weave=w.weave)


def process_fields(ctx: PassContext, arcs: tuple[WeldArc, ...]) -> dict:
    """The Plan's weld-process fields (``Plan.seam_T_S_T1`` ... ``Plan.weave``) of ``arcs``
    (those planned), or none of them for a pass without angle table or weave."""
    out: dict = {}
    if arcs and arcs[0].T_S_T1 is not None:
        T_S = np.concatenate([a.T_S_T1 for a in arcs])
        out["seam_T_S_T1"] = T_S
        # the table's own values at the samples (what the check measures against)
        out["seam_table_angles"] = np.concatenate([np.stack(a.table_angles, -1) for a in arcs])
    if arcs and arcs[0].weave is not None:
        out["seam_weave"] = np.concatenate([a.weave for a in arcs])
        out["seam_lateral"] = np.concatenate([a.lateral for a in arcs])
        out["weave"] = ctx.weave
    if out:
        out["seam_s"] = np.concatenate([a.frames.s - a.frames.s[0] for a in arcs])
    return out
