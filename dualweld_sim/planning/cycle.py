"""Cycle time of a planned pass: total, arc-on, air moves and dwell, per segment and per pass.

Read from the plan's segments alone (times in s):

- ``arc_on_s``: the segments with the arc on (``Segment.welding``), travel and dwell alike;
- ``dwell_s``: of those, the time the torch rests on the seam with the arc on (start and crater
  dwell, ``Segment.dwell``);
- ``travel_s``: arc on and moving along the seam (``arc_on_s - dwell_s``);
- ``air_s``: arc off: approach, retract and the joint-space air moves between and home.

``total_s = arc_on_s + air_s``. report.json's ``cycle_time`` (report.md's "Cycle time" is
``report/cycle_table.py``).
"""
from __future__ import annotations

import numpy as np

from .plan import Plan, Segment


def segment_kind(s: Segment) -> str:
    """"dwell", "weld" (arc on, travelling) or "air" (arc off)."""
    if s.welding:
        return "dwell" if s.dwell else "weld"
    return "air"


def _totals(segments: list[Segment]) -> dict[str, float]:
    by = {"weld": 0.0, "dwell": 0.0, "air": 0.0}
    for s in segments:
        by[segment_kind(s)] += s.t1 - s.t0
    return {"total_s": by["weld"] + by["dwell"] + by["air"], "arc_on_s": by["weld"] + by["dwell"],
            "travel_s": by["weld"], "dwell_s": by["dwell"], "air_s": by["air"]}


def cycle_time(plan: Plan) -> dict:
    """report.json's ``cycle_time``: the totals, then per pass (segments grouped by
    ``Segment.pass_name``, in order; one pass "pass1" when the plan has no passes) and per
    segment (name, kind, pass, duration)."""
    passes: dict[str, list[Segment]] = {}
    for s in plan.segments:
        passes.setdefault(s.pass_name or "pass1", []).append(s)
    return {
        **_totals(plan.segments),
        "passes": [{"name": n, **_totals(segs)} for n, segs in passes.items()],
        "segments": [{"name": s.name, "kind": segment_kind(s),
                      "pass": s.pass_name or "pass1",
                      "duration_s": s.t1 - s.t0} for s in plan.segments],
    }


def travel_speed(plan: Plan, s: Segment) -> float:
    """The constant (largest) travel speed (m/s) of weld segment ``s`` along its seam samples,
    relative to the part (seam points in the cell's work frame)."""
    idx = plan.weld_index[s.i0:s.i1 + 1]
    idx = idx[idx >= 0]
    if len(idx) < 2:
        return 0.0
    return float(np.max(np.linalg.norm(np.diff(plan.seam_p[idx], axis=0), axis=1)) /
                 (plan.t[1] - plan.t[0]))


def schedule_report(schedule, plan: Plan) -> dict:
    """report.json's ``weld_schedule``: the scene's ``[schedule]`` (``scenefile.schedule``) for
    the seam and for each weld segment of the plan (dwell segments excluded), in the scene's
    units; a segment's ``speed_mm_s`` is its schedule's, else the plan's constant travel
    speed; ``start_dwell_s`` / ``crater_dwell_s`` as planned (whole samples)."""
    segs = plan.segments
    out = {"seam": schedule.seam.as_dict(), "segments": []}
    for i, s in enumerate(segs):
        if not s.welding or s.dwell:
            continue
        d = {"segment": s.name, **schedule.for_segment(s.name).as_dict(travel_speed(plan, s))}
        # the dwells are the segments right before / after the weld (arc on, at rest)
        before = segs[i - 1] if i > 0 and segs[i - 1].dwell else None
        after = segs[i + 1] if i + 1 < len(segs) and segs[i + 1].dwell else None
        d["start_dwell_s"] = before.t1 - before.t0 if before else 0.0
        d["crater_dwell_s"] = after.t1 - after.t0 if after else 0.0
        out["segments"].append(d)
    return out
