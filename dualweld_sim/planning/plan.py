"""The plan every cell kind's planner returns: named segments, the joint table, the seam welded
at each sample and, if planning stopped, the failure record.

Tables, the failed-plan report, plots, the MP4 and JUnit are written from this type alone
(``report/outputs.py``), once for every cell.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Segment:
    """A named time span of the pass: samples [i0, i1] inclusive, times t0..t1 (s); welding:
    the arc is on; dwell: the arc is on with the torch at rest on the seam (start or crater
    dwell; welding too); pass_name: the weld pass it belongs to ("" in a single-pass plan)."""

    name: str
    i0: int
    i1: int
    t0: float
    t1: float
    welding: bool
    dwell: bool = False
    pass_name: str = ""


@dataclass(frozen=True)
class PlanFailure:
    """Why and where planning stopped: time (s), segment, cause, evidence."""

    time: float
    segment: str
    cause: str  # "reach", "joint_range", "singularity", "branch_jump", "joint_speed", ...
    robot: str
    detail: str

    def as_dict(self) -> dict:
        """report.json's ``failure``."""
        return {"time_s": self.time, "segment": self.segment, "cause": self.cause,
                "robot": self.robot, "detail": self.detail}


@dataclass(frozen=True)
class Plan:
    """A planned pass of a cell.

    t (N,) s; q (N, n) rad in the cell's joint order (``CellKind.joints``); weld_index (N,)
    index into the seam arrays (-1 when not welding); seam_p / seam_t / seam_n (M, 3) point,
    unit tangent and surface normal in the cell's work frame (site ``work_frame``); seam_time
    (M,) the pass time of each seam sample (s); T_S_T1 (4, 4) the set torch frame in the seam
    frame; failure when planning stopped (the samples are those planned up to it); notes for
    the log; detail the planner's own record (the cell's metrics and plots read it); passes the
    layers of a multi-pass plan (T_S_T1 is then its first pass's).

    Weld process along the seam (each None when the scene has none): seam_T_S_T1 (M, 4, 4) the
    set torch frame per seam sample where it changes along the seam (an angle table; T_S_T1
    is then the lifted torch's), seam_table_angles (M, 2) the table's work and travel angle
    (rad) at each seam sample; seam_weave (M,) m the weave's offset of each seam point (seam_p
    is the woven point) along seam_lateral (M, 3) (unit, work frame) from the seam centre
    line, or (M, 2) m: the offset along the seam tangent (x) and along seam_lateral (y), seam_s (M,) m the arc length of each sample from its arc's start, and weave the
    scene's ``planning.weave.WeaveSpec``.
    """

    t: np.ndarray
    q: np.ndarray
    segments: list[Segment]
    weld_index: np.ndarray
    seam_p: np.ndarray
    seam_t: np.ndarray
    seam_n: np.ndarray
    seam_time: np.ndarray
    T_S_T1: np.ndarray
    failure: PlanFailure | None = None
    notes: list[str] = field(default_factory=list)
    detail: Any = None
    #: the layers of a multi-pass plan (``planning.passes.PassLayout``); None for one pass
    passes: Any = None
    seam_T_S_T1: np.ndarray | None = None
    seam_table_angles: np.ndarray | None = None
    seam_weave: np.ndarray | None = None
    seam_lateral: np.ndarray | None = None
    seam_s: np.ndarray | None = None
    weave: Any = None

    def segment_spans(self) -> list[tuple[str, float, float]]:
        """(name, t0, t1) of each segment, for plots."""
        return [(s.name, s.t0, s.t1) for s in self.segments]
