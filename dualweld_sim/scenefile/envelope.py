"""The scene envelope: the tables every cell kind reads the same way.

``[scene]`` (name, description, cell), ``[motion]`` (sample step, joint accelerations and jerks,
transition speed, approach speed), ``[limits]`` (the checks' limits), ``[sim]`` (MuJoCo timestep),
``[output]`` (MP4 and plots) and ``[schedule]`` (the weld schedule, ``scenefile/schedule.py``). Same keys, same validation, same messages in every cell; a cell
supplies only how many joints ``max_accel_deg_s2`` has and its default values. SI inside.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from .reader import SceneReader
from .schedule import SCHEDULE_KEYS, WeldSchedule, read_schedule

#: the envelope's tables and their keys
SCHEMA: dict[str, set[str]] = {
    "scene": {"name", "description", "cell"},
    "motion": {"dt_s", "max_accel_deg_s2", "max_jerk_deg_s3", "transition_speed_fraction",
               "approach_speed_mm_s"},
    "limits": {"max_planned_seam_deviation_mm", "max_seam_deviation_mm",
               "max_downhand_deviation_deg", "max_torch_angle_deviation_deg",
               "min_clearance_mm", "budget_s", "budget_gb"},
    "sim": {"timestep_s"},
    "output": {"video", "width", "height", "fps", "plots", "html"},
    "schedule": SCHEDULE_KEYS,
    "export": {"dialects", "tolerance_mm", "tolerance_deg", "write"},
}
DEFAULT_CELL = "zhang2012"
#: the robot-program dialects ``[export] dialects`` may name (program.registry has one package
#: for each; tests/test_program.py checks that the two lists agree)
EXPORT_DIALECTS = ("krl", "rapid")
#: without ``[motion] max_jerk_deg_s3`` a joint's jerk limit is its acceleration limit over this
#: time (s): the acceleration ramps from 0 to its limit in 50 ms
DEFAULT_JERK_RISE_S = 0.05


@dataclass(frozen=True)
class MotionSpec:
    """Sampling and transition limits: plan step dt (s), max_accel (n,) rad/s^2 and max_jerk
    (n,) rad/s^3 per joint of the cell's joint vector (per arm for the two-robot cell), the
    transition speed as a fraction of each joint's limit, the approach speed along the torch
    axis (m/s). max_jerk defaults to max_accel / ``DEFAULT_JERK_RISE_S`` (each joint reaches
    its acceleration limit in 50 ms)."""

    dt: float
    max_accel: np.ndarray
    transition_speed_fraction: float
    approach_speed: float
    max_jerk: np.ndarray


@dataclass(frozen=True)
class LimitsSpec:
    """Check limits (m, rad), and the run's cost budget: wall time (s) and peak memory (bytes)
    that the estimates of :mod:`dualweld_sim.budget` may not exceed."""

    max_planned_seam_deviation: float
    max_seam_deviation: float
    max_downhand_deviation: float
    max_torch_angle_deviation: float
    min_clearance: float
    budget_s: float = 600.0
    budget_bytes: float = 4e9


@dataclass(frozen=True)
class OutputSpec:
    """What a run writes besides the report and the tables: the MP4 (and its frame size in
    pixels and rate in frames/s), the plots and the 3-D view pass.html."""

    video: bool
    width: int
    height: int
    fps: int
    plots: bool = True
    html: bool = True


@dataclass(frozen=True)
class ExportSpec:
    """The robot programs a run writes (``[export]``): the dialects (None: the cell's own
    choice, see ``program.cells``), the tolerances the controller's interpolation between the
    chosen targets must keep to the planned seam (m, rad), and whether ``run`` writes them."""

    dialects: tuple[str, ...] | None = None
    tolerance: float = 5e-5
    tolerance_angle: float = float(np.deg2rad(0.1))
    write: bool = True


@dataclass(frozen=True)
class Envelope:
    """The envelope of one scene file, validated (SI). Every cell kind's scene dataclass
    derives from it, so the pipeline reads these fields the same way in every cell; ``cell``
    (a class attribute of each cell's scene) names the kind."""

    cell: ClassVar[str] = ""

    name: str
    path: Path
    description: str
    motion: MotionSpec
    limits: LimitsSpec
    output: OutputSpec
    timestep: float
    export: ExportSpec
    schedule: WeldSchedule

    def fields(self) -> dict:
        """The envelope's values as keyword arguments of a cell's scene dataclass."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(Envelope)}


def read_cell_name(r: SceneReader, cells: list[str]) -> str:
    """``[scene] cell``: one of the registered cell kinds (default zhang2012)."""
    if not isinstance(r.data.get("scene", {}), dict):
        raise r.fail("scene", "must be a table")
    sc = r.data.get("scene", {})
    return r.choice("scene", sc, "cell", DEFAULT_CELL, cells, "cell")


def read_envelope(r: SceneReader, n_accel: int, accel_default_deg_s2: list[float]
                  ) -> Envelope:
    """Read and validate the envelope tables (the reader's schema must include them)."""
    sc = r.table("scene", required=False)
    p = r.path
    env = Envelope(name=r.text_line("scene", sc, "name", p.stem),
                   path=p.resolve(),
                   description=r.string("scene", sc, "description", ""),
                   motion=_motion(r, n_accel, accel_default_deg_s2),
                   limits=_limits(r), output=_output(r),
                   timestep=r.number("sim", r.table("sim", required=False), "timestep_s",
                                     0.002, lo=1e-5, hi=0.01),
                   export=_export(r),
                   schedule=read_schedule(r))
    _check_steps(r, env.motion.dt, env.timestep)
    return env


#: how far (s) a plan step may be from a whole number of MuJoCo steps (the simulation's test)
STEP_TOL_S = 1e-9


def _check_steps(r: SceneReader, dt: float, timestep: float) -> None:
    """The plan step ``[motion] dt_s`` must be a whole number (>= 1) of MuJoCo time steps
    ``[sim] timestep_s``: the servo holds each plan sample's set-point for whole steps."""
    sub = round(dt / timestep)
    if sub >= 1 and abs(sub * timestep - dt) <= STEP_TOL_S:
        return
    lo, hi = max(1, math.floor(dt / timestep)), max(1, math.ceil(dt / timestep))
    near = sorted({f"{k * timestep:.6g}" for k in (lo, hi)})
    div = sorted({f"{dt / k:.6g}" for k in (lo, hi) if dt / k <= 0.01})
    mo, si = r.data.get("motion", {}), r.data.get("sim", {})
    ts_line = r.line_of("sim", "timestep_s") if "timestep_s" in si else None
    ts_at = f" (line {ts_line})" if ts_line else "" if "timestep_s" in si else " (the default)"
    dt_at = "" if "dt_s" in mo else " (the default)"
    raise r.fail("motion", f"dt_s = {dt:g}{dt_at} must be a whole multiple of [sim] timestep_s "
                 f"= {timestep:g}{ts_at}: the plan step is held for whole MuJoCo steps; for this "
                 f"timestep_s, dt_s = {' or '.join(near)}"
                 + (f"; for this dt_s, timestep_s = {' or '.join(div)}" if div else ""),
                 "dt_s" if "dt_s" in mo else None)


def _motion(r: SceneReader, n_accel: int, default_deg_s2: list[float]) -> MotionSpec:
    mo = r.table("motion", required=False)
    accel_deg_s2 = r.vector("motion", mo, "max_accel_deg_s2", n_accel, default_deg_s2, lo=0.0,
                            hi=100_000.0)
    motion = MotionSpec(
        dt=r.number("motion", mo, "dt_s", 0.01, lo=1e-4, hi=0.1),
        max_accel=np.deg2rad(accel_deg_s2),
        max_jerk=np.deg2rad(r.vector("motion", mo, "max_jerk_deg_s3", n_accel,
                                     list(np.asarray(accel_deg_s2) / DEFAULT_JERK_RISE_S),
                                     lo=0.0, hi=1e7)),
        transition_speed_fraction=r.number("motion", mo, "transition_speed_fraction", 0.5,
                                           lo=0.01, hi=1.0),
        approach_speed=r.number("motion", mo, "approach_speed_mm_s", 50.0, lo=1.0,
                                hi=2000.0) * 1e-3,
    )
    if np.any(motion.max_accel <= 0):
        raise r.fail("motion", "max_accel_deg_s2 must be > 0 for every joint",
                     "max_accel_deg_s2")
    if np.any(motion.max_jerk <= 0):
        raise r.fail("motion", "max_jerk_deg_s3 must be > 0 for every joint", "max_jerk_deg_s3")
    return motion


def _limits(r: SceneReader) -> LimitsSpec:
    li = r.table("limits", required=False)
    return LimitsSpec(
        max_planned_seam_deviation=r.number("limits", li, "max_planned_seam_deviation_mm", 0.001,
                                            positive=True, hi=1000.0) * 1e-3,
        max_seam_deviation=r.number("limits", li, "max_seam_deviation_mm", 0.5,
                                    positive=True, hi=1000.0) * 1e-3,
        max_downhand_deviation=np.deg2rad(r.number("limits", li, "max_downhand_deviation_deg",
                                                   0.1, positive=True, hi=180.0)),
        max_torch_angle_deviation=np.deg2rad(r.number("limits", li,
                                                      "max_torch_angle_deviation_deg", 0.1,
                                                      positive=True, hi=180.0)),
        min_clearance=r.number("limits", li, "min_clearance_mm", 5.0, lo=0.0, hi=1000.0) * 1e-3,
        budget_s=r.number("limits", li, "budget_s", 600.0, lo=1.0, hi=1e6),
        budget_bytes=r.number("limits", li, "budget_gb", 4.0, lo=0.1, hi=1e4) * 1e9,
    )


def _export(r: SceneReader) -> ExportSpec:
    ex = r.table("export", required=False)
    dialects = None
    if "dialects" in ex:
        v = ex["dialects"]
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise r.fail("export", f"dialects must be a list of names, got {v!r}", "dialects")
        for x in v:
            r.choice("export", {"dialects": x}, "dialects", None, EXPORT_DIALECTS, "dialect")
        dialects = tuple(dict.fromkeys(v))
    return ExportSpec(
        dialects=dialects,
        tolerance=r.number("export", ex, "tolerance_mm", 0.05, positive=True, hi=10.0) * 1e-3,
        tolerance_angle=float(np.deg2rad(r.number("export", ex, "tolerance_deg", 0.1,
                                                  positive=True, hi=10.0))),
        write=r.boolean("export", ex, "write", True))


def _output(r: SceneReader) -> OutputSpec:
    out = r.table("output", required=False)
    spec = OutputSpec(
        video=r.boolean("output", out, "video", True),
        width=r.integer("output", out, "width", 960, lo=16, hi=7680),
        height=r.integer("output", out, "height", 540, lo=16, hi=4320),
        fps=r.integer("output", out, "fps", 30, lo=1, hi=240),
        plots=r.boolean("output", out, "plots", True),
        html=r.boolean("output", out, "html", True),
    )
    for key in ("width", "height"):   # H.264 with yuv420p: even sizes (render.video's rule)
        v = getattr(spec, key)
        if v % 2:
            raise r.fail("output", f"{key} = {v} must be even (H.264 video): {v - 1} or "
                         f"{v + 1}", key)
    return spec
