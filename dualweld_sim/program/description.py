"""The dialect-neutral robot program of a run, built once and handed to every writer.

A program is a list of :class:`Move`. Every move ends at a plan sample, whose joints (``q``,
the whole cell's vector) give the targets' configurations; Cartesian moves carry the torch
tip's pose in the work object (and the part robot's TCP in its base in the two-robot cell),
the positioner's axes ride along in ``q``. Weld moves are the reduced targets of the planner's
welding segments (:mod:`program.reduce`); the approach / retract of a segment that is a straight
line in the work object with the carrier at rest is one linear move; every other segment is a
joint move over the planned duration. SI units, radians.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..planning.timing import QUINTIC_PEAK_VEL
from . import cells
from .reduce import PathSamples, fits_linear, reduce_path
from .runinfo import RunData


@dataclass(frozen=True)
class ArcData:
    """The process data of a weld move: travel speed (m/s), current (A), voltage (V), wire feed
    (m/s) (None where the scene gives none), the weld's start and crater dwell (s, arc on, at
    rest) and its weave (plan.json's dict: shape, amplitude_m, wavelength_m, dwell_*_m) or
    None; ``segment`` the plan's weld segment."""

    segment: str
    speed: float
    current: float | None = None
    voltage: float | None = None
    wire_feed: float | None = None
    start_dwell: float = 0.0
    crater_dwell: float = 0.0
    weave: dict | None = None

    @property
    def weld_key(self) -> tuple:
        """What one welddata holds: speed and the arc's current, voltage, wire feed."""
        return (self.speed, self.current, self.voltage, self.wire_feed)


@dataclass(frozen=True)
class Move:
    """One motion instruction.

    kind "joint" (to ``q`` over ``duration`` s), "linear" or "circular" (through ``q_via``'s
    pose) at ``speed`` m/s of the torch tip relative to the work object; ``weld`` the arc burns
    during the move; ``stop`` a stop point at its end (fine); ``segment`` the plan segment;
    ``arc`` the weld's process data (on every move of a weld run and the move into it);
    ``dwell_after`` s at rest with the arc on after the move (start / crater dwell)."""

    kind: str
    q: np.ndarray
    torch: np.ndarray | None = None
    carrier: np.ndarray | None = None
    q_via: np.ndarray | None = None
    torch_via: np.ndarray | None = None
    carrier_via: np.ndarray | None = None
    speed: float = 0.0
    duration: float = 0.0
    weld: bool = False
    stop: bool = True
    segment: str = ""
    arc: ArcData | None = None
    dwell_after: float = 0.0


@dataclass(frozen=True)
class ProgramDescription:
    """A whole program: the start joints (n,), the moves, the cell's kinematics (``kin``,
    program.cells), weld speed (m/s), the path acceleration that gives the planner's speed
    ramps (m/s^2), the joint-move speed fraction, names; counts for the report."""

    scene: str
    cell: str
    kin: object
    start: np.ndarray
    moves: tuple[Move, ...]
    weld_speed: float
    path_accel: float
    joint_speed_fraction: float
    joint_names: tuple[str, ...]
    planned_weld_samples: int
    tolerance: float
    tolerance_angle: float
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def weld_targets(self) -> int:
        """Targets of the weld moves (via points included) plus the seam start."""
        n = sum(1 + (m.q_via is not None) for m in self.moves if m.weld)
        starts = sum(1 for i, m in enumerate(self.moves)
                     if m.weld and (i == 0 or not self.moves[i - 1].weld))
        return n + starts


def _path(kin, q: np.ndarray) -> PathSamples:
    car = kin.carrier_pose(q)
    axes = q[:, 6:] if kin.carrier == "axes" else np.zeros((len(q), 0))
    return PathSamples(T=kin.torch_in_wobj(q), carrier=car, axes=axes)


def _at_rest(kin, q: np.ndarray, tol: float, tol_angle: float) -> bool:
    c = kin.carrier_joints(q)
    return bool(np.all(np.abs(c - c[0]) <= 1e-9))


def build(run: RunData, circular: bool = True) -> ProgramDescription:
    """The program of ``run`` (its plan.json ``export`` tolerances)."""
    info = run.info
    kin = cells.kinematics(run.cell, info["kinematics"])
    tol = float(info["export"]["tolerance_m"])
    tol_a = float(info["export"]["tolerance_rad"])
    v_weld = float(info["weld_speed_m_s"])
    ramp = float(info["ramp_s"])
    v_app = float(info["approach_speed_m_s"])
    moves: list[Move] = []
    q, t = run.q, run.t
    n_weld = 0
    schedules = {d["segment"]: d for d in info.get("weld_schedules", [])}
    for seg in run.segments:
        qs = q[seg.i0:seg.i1 + 1]
        if seg.dwell:     # at rest, arc on: the weld's start / crater dwell (ArcData)
            continue
        if len(qs) < 2:
            continue
        if seg.welding:
            n_weld += len(qs)
            arc = _arc_data(seg.name, schedules.get(seg.name), v_weld)
            path = _path(kin, qs)
            if not moves or moves[-1].kind == "joint":
                # the arc starts with a linear move onto the seam start (ArcLStart): here of
                # zero length, from where the joint move stopped
                moves.append(_cart(kin, qs, path, 0, None, v_app, False, seg.name))
            # the move into the weld ignites the arc at its end, which dwells there
            if not moves[-1].weld:
                moves[-1] = replace(moves[-1], arc=arc, dwell_after=arc.start_dwell)
            for pc in reduce_path(path, tol, tol_a, circular=circular):
                moves.append(replace(_cart(kin, qs, path, pc.b, pc.via, arc.speed, True,
                                           seg.name), arc=arc))
            moves[-1] = replace(moves[-1], stop=True, dwell_after=arc.crater_dwell)
            continue
        path = _path(kin, qs)
        if _at_rest(kin, qs, tol, tol_a) and \
                np.linalg.norm(path.T[-1, :3, 3] - path.T[0, :3, 3]) > 1e-6 and \
                fits_linear(path, 0, len(qs) - 1, tol, tol_a):
            moves.append(_cart(kin, qs, path, len(qs) - 1, None, v_app, False, seg.name))
        else:
            moves.append(Move("joint", qs[-1].copy(), duration=float(t[seg.i1] - t[seg.i0]),
                              segment=seg.name))
    # weld moves fly by (zone) except the last of each welding segment
    out = []
    for i, m in enumerate(moves):
        nxt = moves[i + 1] if i + 1 < len(moves) else None
        out.append(_replace_stop(m, not (m.weld and nxt is not None and nxt.weld)))
    return ProgramDescription(
        scene=info["scene"], cell=run.cell, kin=kin, start=q[0].copy(), moves=tuple(out),
        weld_speed=v_weld, path_accel=QUINTIC_PEAK_VEL * v_weld / max(ramp, 1e-3),
        joint_speed_fraction=float(info["transition_speed_fraction"]),
        joint_names=tuple(info["joints"]["names"]), planned_weld_samples=n_weld,
        tolerance=tol, tolerance_angle=tol_a)


def _replace_stop(m: Move, stop: bool) -> Move:
    return replace(m, stop=stop)


def _arc_data(segment: str, d: dict | None, v_weld: float) -> ArcData:
    """The process data of a weld segment from plan.json's ``weld_schedules`` entry (runs
    written before it existed: the cell's weld speed only)."""
    if d is None:
        return ArcData(segment, v_weld)
    return ArcData(segment, d["speed_m_s"] if d["speed_m_s"] is not None else v_weld,
                   d["current_a"], d["voltage_v"], d["wire_feed_m_s"],
                   float(d["start_dwell_s"]), float(d["crater_dwell_s"]), d["weave"])


def _cart(kin, qs: np.ndarray, path: PathSamples, b: int, via: int | None, speed: float,
          weld: bool, segment: str) -> Move:
    car = path.carrier
    return Move("circular" if via is not None else "linear", qs[b].copy(),
                torch=path.T[b].copy(), carrier=None if car is None else car[b].copy(),
                q_via=None if via is None else qs[via].copy(),
                torch_via=None if via is None else path.T[via].copy(),
                carrier_via=None if (via is None or car is None) else car[via].copy(),
                speed=speed, weld=weld, segment=segment)


def pose_mm_quat(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, y, z) mm and the unit quaternion (q1 = w, q2, q3, q4), w >= 0, of a pose (4, 4)."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
    qq = np.array([w, x, y, z])
    if qq[0] < 0:
        qq = -qq
    return T[:3, 3] * 1e3, qq


def pose_mm_abc(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(X, Y, Z) mm and KUKA's (A, B, C) deg, R = Rz(A) Ry(B) Rx(C), of a pose (4, 4)."""
    import warnings

    from scipy.spatial.transform import Rotation

    with warnings.catch_warnings():  # at B = +-90 deg scipy sets C = 0: still the same rotation
        warnings.simplefilter("ignore", UserWarning)
        abc = Rotation.from_matrix(T[:3, :3]).as_euler("ZYX", degrees=True)
    return T[:3, 3] * 1e3, abc

