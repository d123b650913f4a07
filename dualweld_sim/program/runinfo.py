"""What a finished run left for its robot programs: ``plan.json`` (written by the run beside
trajectory.csv) with the segments, the joints and their limits, the torch frame in the seam
frame, the weld speed, the check limits, the ``[export]`` settings and the cell's kinematics;
read back with trajectory.csv and seam.csv into :class:`RunData`. SI units, radians.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from . import cells

PLAN_JSON = "plan.json"
FORMAT = 1


@dataclass(frozen=True)
class RunSegment:
    """A plan segment: samples i0..i1 inclusive, welding or not; a dwell (arc on, the torch at
    rest on a weld's start or end: ``[schedule]`` start / crater dwell) has no seam rows."""

    name: str
    i0: int
    i1: int
    welding: bool
    dwell: bool = False


@dataclass(frozen=True)
class RunData:
    """A planned pass as the run wrote it: t (N,) s, q (N, n) rad, the segments, the seam rows
    (M, 3) in the work frame (point m, unit normal, unit tangent, one per welding sample in
    order) and plan.json's dict (``info``)."""

    t: np.ndarray
    q: np.ndarray
    segments: tuple[RunSegment, ...]
    seam_p: np.ndarray
    seam_n: np.ndarray
    seam_t: np.ndarray
    info: dict

    @property
    def cell(self) -> str:
        return self.info["cell"]

    @property
    def dt(self) -> float:
        return float(self.info["dt_s"])

    def weld_rows(self) -> list[tuple[RunSegment, int]]:
        """Each welding segment (dwells aside) with the index of its first seam row."""
        out, k = [], 0
        for s in self.segments:
            if s.welding and not s.dwell:
                out.append((s, k))
                k += s.i1 - s.i0 + 1
        return out


def _jerk(scene: Any, joints: Any) -> np.ndarray:
    """The joints' jerk limits (rad/s^3): the scene's [motion] max_jerk per joint where it gives
    one per joint, else each joint's acceleration limit over DEFAULT_JERK_RISE_S."""
    from ..scenefile.envelope import DEFAULT_JERK_RISE_S

    jm = np.asarray(getattr(scene.motion, "max_jerk", ()), dtype=float).ravel()
    n = len(joints.max_accel)
    if len(jm) == n:
        return jm
    if len(jm) and n % len(jm) == 0:        # one list for each of the cell's robots
        return np.tile(jm, n // len(jm))
    return np.asarray(joints.max_accel, dtype=float) / DEFAULT_JERK_RISE_S


def plan_info(scene: Any, cell: str, plan: Any, joints: Any) -> dict:
    """plan.json's content for a planned pass (``scene`` the cell's task)."""
    lim = scene.limits
    ex = scene.export
    info = {
        "format": FORMAT, "scene": scene.name, "cell": cell, "dt_s": float(plan.t[1] - plan.t[0]),
        "joints": {"names": list(joints.names), "lower": joints.lower.tolist(),
                   "upper": joints.upper.tolist(), "max_speed": joints.max_speed.tolist(),
                   "max_accel": joints.max_accel.tolist(),
                   "max_jerk": _jerk(scene, joints).tolist()},
        "segments": [{"name": s.name, "i0": int(s.i0), "i1": int(s.i1),
                      "welding": bool(s.welding), "dwell": bool(getattr(s, "dwell", False))}
                     for s in plan.segments],
        "weld_schedules": weld_schedules(scene, plan),
        "T_S_T1": np.asarray(plan.T_S_T1).tolist(),
        "transition_speed_fraction": float(scene.motion.transition_speed_fraction),
        "approach_speed_m_s": float(scene.motion.approach_speed),
        "limits": {"max_planned_seam_deviation": lim.max_planned_seam_deviation,
                   "max_seam_deviation": lim.max_seam_deviation,
                   "max_downhand_deviation": lim.max_downhand_deviation,
                   "max_torch_angle_deviation": lim.max_torch_angle_deviation,
                   "min_clearance": lim.min_clearance},
    }
    if getattr(plan, "seam_T_S_T1", None) is not None:  # an angle table: the axis per seam row
        info["seam_torch_axis_S"] = np.asarray(plan.seam_T_S_T1)[:, :3, 2].tolist()
    elif getattr(plan, "passes", None) is not None:  # [[passes]]: each pass's own axis
        info["seam_torch_axis_S"] = plan.passes.seam_axis(np.arange(len(plan.seam_p))).tolist()
    info.update(cells.run_info(cell, scene))
    info["export"] = {"dialects": list(ex.dialects) if ex.dialects is not None
                      else info["default_dialects"],
                      "tolerance_m": ex.tolerance, "tolerance_rad": ex.tolerance_angle}
    return info


def weld_schedules(scene: Any, plan: Any) -> list[dict]:
    """Per weld segment of the plan (dwells aside), what its program carries: the scene's
    ``[schedule]`` for it (``scenefile.schedule``: speed m/s or None for the cell's weld speed,
    current A, voltage V, wire feed m/s, each None where the scene gives none), the start and
    crater dwell as planned (s, the dwell segments' durations) and the ``[weave]``
    (``planning.weave``) in lengths at the segment's speed (m), or None."""
    sched = getattr(scene, "schedule", None)
    weave = getattr(getattr(scene, "weld", None), "weave", None)
    segs = list(plan.segments)
    out = []
    for i, s in enumerate(segs):
        if not s.welding or getattr(s, "dwell", False):
            continue
        a = sched.for_segment(s.name) if sched is not None else None
        before = segs[i - 1] if i > 0 and getattr(segs[i - 1], "dwell", False) else None
        after = segs[i + 1] if i + 1 < len(segs) and getattr(segs[i + 1], "dwell", False) \
            else None
        d = {"segment": s.name,
             "speed_m_s": None if a is None else a.speed,
             "current_a": None if a is None else a.current,
             "voltage_v": None if a is None else a.voltage,
             "wire_feed_m_s": None if a is None else a.wire_feed,
             "start_dwell_s": float(before.t1 - before.t0) if before else 0.0,
             "crater_dwell_s": float(after.t1 - after.t0) if after else 0.0,
             "weave": None}
        if weave is not None:
            speed = a.speed if a is not None and a.speed is not None else scene.weld.speed
            w = weave.at_speed(speed)
            d["weave"] = {"shape": w.shape, "amplitude_m": w.amplitude,
                          "wavelength_m": w.wavelength, "dwell_left_m": w.left,
                          "dwell_centre_m": w.centre, "dwell_right_m": w.right}
        out.append(d)
    return out


def write_plan_json(path: Path, info: dict) -> None:
    path.write_text(json.dumps(info, indent=1) + "\n", encoding="utf-8")


def _table(path: Path) -> tuple[list[str], np.ndarray]:
    if not path.is_file():
        raise InputError(f"{path}: missing (is this the folder of a finished run?)")
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    try:
        rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise InputError(f"{path}: not a table of numbers ({exc})") from None
    return header, rows


def load_run(run_dir: Path) -> RunData:
    """The run in ``run_dir``: plan.json, trajectory.csv and seam.csv (InputError naming the
    file when one is missing or does not fit the others)."""
    run_dir = Path(run_dir)
    pj = run_dir / PLAN_JSON
    if not pj.is_file():
        raise InputError(f"{pj}: missing; runs made before robot programs existed have no "
                         "plan.json: run the scene again")
    try:
        info = json.loads(pj.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise InputError(f"{pj}:{exc.lineno}: not JSON ({exc.msg})") from None
    if info.get("format") != FORMAT:
        raise InputError(f"{pj}: format {info.get('format')!r}, this version reads {FORMAT}")
    header, traj = _table(run_dir / "trajectory.csv")
    names = info["joints"]["names"]
    if header[1:] != names:
        raise InputError(f"{run_dir / 'trajectory.csv'}: columns {header[1:]} are not the "
                         f"joints of plan.json {names}")
    _, seam = _table(run_dir / "seam.csv")
    segs = tuple(RunSegment(s["name"], int(s["i0"]), int(s["i1"]), bool(s["welding"]),
                            bool(s.get("dwell", False))) for s in info["segments"])
    n_weld = sum(s.i1 - s.i0 + 1 for s in segs if s.welding and not s.dwell)
    if n_weld != len(seam):
        raise InputError(f"{run_dir / 'seam.csv'}: {len(seam)} rows, the welding segments of "
                         f"plan.json have {n_weld} samples")
    if segs and segs[-1].i1 != len(traj) - 1:
        raise InputError(f"{run_dir / 'trajectory.csv'}: {len(traj)} rows, plan.json's "
                         f"segments end at sample {segs[-1].i1}")
    return RunData(t=traj[:, 0], q=traj[:, 1:], segments=segs, seam_p=seam[:, 1:4],
                   seam_n=seam[:, 4:7], seam_t=seam[:, 7:10], info=info)
