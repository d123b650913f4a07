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
from ....planning.downhand import TorchAngles, WeldSpot, torch_pose, work_frame_poses
from ....planning.weave import lateral_in_seam_frame
from ....planning.timing import QUINTIC_PEAK_VEL, round_up, smoothstep5, weld_profile


@dataclass(frozen=True)
class WeldArc:
    """Weld arc k of the seam, resampled for the weld profile: frames in work_frame (m) and
    r2's flange targets (n, 4, 4) in R2, one per sample; the start and crater dwell (s) of its
    schedule (``[schedule]``, segment ``weld_arc<k>``); with ``[weave]``, frames.p is the woven
    path: the seam point + weave (n,) m * lateral (n, 3) (unit, work_frame), t and n the seam's."""

    k: int
    frames: SeamFrames
    targets: np.ndarray
    start_dwell: float = 0.0
    crater_dwell: float = 0.0
    weave: np.ndarray | None = None
    lateral: np.ndarray | None = None


@dataclass(frozen=True)
class PassContext:
    """What the steps of ``plan_pass`` need of the scene and the arm.

    dt s; vmax (6,) rad/s (the arms' joint speed limits, the larger per joint); vm12, am12, jm12
    (12,) rad/s, rad/s^2, rad/s^3 the limits of a joint-space move of both robots; min_clearance m; lift m; T_R1_T1, T_weld1
    (4, 4) the torch tip and r1's flange while welding, T_E1_T1 flange -> tip, T_app
    (n_app, 4, 4) r1's flange from lifted to the weld pose, all in R1; home1, home2 (6,) rad or
    None as the scene gives them; arcs the weld arcs in the order welded.
    """

    dt: float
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
    arcs = []
    for k in w.arcs:
        sch = scene.schedule.for_segment(f"weld_arc{k}")
        arc = seam.arc(k)
        length = resample_arclength(arc, s_query=np.array([0.0, 1e9])).length
        speed = sch.speed if sch.speed is not None else w.speed
        prof = weld_profile(length, speed, w.ramp, dt)
        frames = resample_arclength(arc, s_query=prof.s)
        y = lat = None
        if w.weave is not None or any(w.offset):
            frames, y, lat = _woven(scene, frames, speed)
        arcs.append(WeldArc(k, frames, _flange2_targets(scene, work_frame_poses(spot, frames)),
                            start_dwell=sch.start_dwell, crater_dwell=sch.crater_dwell,
                            weave=y, lateral=lat))
    return tuple(arcs)


def _woven(scene: Scene, frames: SeamFrames, speed: float
           ) -> tuple[SeamFrames, np.ndarray, np.ndarray]:
    """The seam frames with the scene's weave and the pass's offset (``weld.offset``: lateral
    along the weave's direction, vertical along the normal) added to their points (tangent and
    normal kept: downhand holds for the seam), the weave's offsets (n,) m and their direction
    (n, 3)."""
    w = scene.weld
    y = np.zeros(len(frames.s))
    if w.weave is not None:
        try:
            weave = w.weave.at_speed(speed)
        except ValueError as exc:
            raise InputError(f"{scene.path.name}: [weave] {exc}") from None
        y = weave.offset(frames.s - frames.s[0])
    T_S_T1 = TorchAngles(travel=w.travel_angle, work=w.work_angle, roll=w.torch_roll).T_S_T1()
    lat = frames.rotations() @ lateral_in_seam_frame(T_S_T1)
    lateral, vertical = w.offset
    p = frames.p + (y + lateral)[:, None] * lat + vertical * frames.n
    return SeamFrames(s=frames.s, p=p, t=frames.t, n=frames.n), y, lat


def approach_poses(scene: Scene, T_R1_T1: np.ndarray, dt: float) -> np.ndarray:
    """r1's flange poses (n_app, 4, 4) in R1 lowering the torch tip T_R1_T1 along its axis from
    ``lift`` above to the spot at the approach speed (smoothstep), sampled every dt (s)."""
    w = scene.weld
    lift_T = round_up(QUINTIC_PEAK_VEL * w.lift / scene.motion.approach_speed, dt)
    n_app = int(round(lift_T / dt)) + 1
    s_app = smoothstep5(np.linspace(0.0, 1.0, n_app))[0]
    T_app = T_R1_T1 @ tf.make(p=np.stack([np.zeros(n_app), np.zeros(n_app),
                                          -w.lift * (1.0 - s_app)], axis=-1))
    return T_app @ tf.inv(scene.T_E1_T1)  # (n_app, 4, 4) flange poses, pre -> weld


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
    return PassContext(
        dt=dt, vmax=vmax, vm12=np.concatenate([arm.limits.max_speed * frac,
                                               arm2.limits.max_speed * frac]),
        am12=np.concatenate([amax, amax]),
        jm12=np.concatenate([scene.motion.max_jerk, scene.motion.max_jerk]),
        min_clearance=scene.limits.min_clearance,
        spot=spot, angles=angles, lift=w.lift,
        T_R1_T1=T_R1_T1, T_E1_T1=scene.T_E1_T1, T_weld1=T_R1_T1 @ tf.inv(scene.T_E1_T1),
        T_app=approach_poses(scene, T_R1_T1, dt), home1=scene.home.get("r1"),
        home2=scene.home.get("r2"), arcs=arcs)
