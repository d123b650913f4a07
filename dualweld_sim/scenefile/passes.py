"""Multi-pass welding: the scene's ``[[passes]]`` list (a root pass and its fill passes).

    [[passes]]
    name = "root"                 # a segment-name prefix: letters, digits, _ (default p<k>)
    lateral_mm = 0.0              # across the groove, in the plane the work angle leaves free
    vertical_mm = 0.0             # along the seam's surface normal (out of the groove: +)
    work_angle_shift_deg = 0.0    # added to [weld] work_angle_deg
    travel_angle_shift_deg = 0.0  # added to [weld] travel_angle_deg

    [passes.weave]                # optional: this pass's weave (keys of [weave])
    [passes.schedule]             # optional: this pass's schedule (keys of [[schedule.segments]]
                                  # but segment: speed_mm_s, current_a, voltage_v, ...)

Offsets are in the seam frame S (x_S the travel direction, z_S the surface normal): the planned
tip is seam point + lateral * l + vertical * z_S, l the unit vector across the groove normal to
x_S and to the torch axis (``planning.weave.lateral_in_seam_frame``, the direction the weave
moves in). A pass without ``[passes.weave]`` weaves as the scene's ``[weave]`` (none without
it); a pass's schedule starts from ``[schedule]`` and a ``[[schedule.segments]]`` entry naming
``<pass>_weld_arc<k>`` overrides it for that arc. Without ``[[passes]]`` a scene is one pass, as
before. SI inside (m, rad).
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..errors import InputError
from .reader import SceneReader, show
from .schedule import SEGMENT_KEYS, ArcSchedule, WeldSchedule, segment_values

#: keys of one [[passes]] entry
PASS_KEYS = {"name", "lateral_mm", "vertical_mm", "work_angle_shift_deg",
             "travel_angle_shift_deg", "weave", "schedule"}
#: keys of [passes.schedule]
PASS_SCHEDULE_KEYS = SEGMENT_KEYS - {"segment"}
#: documented ranges: offsets (mm), angle shifts (deg), number of passes
OFFSET_MM = (-50.0, 50.0)
SHIFT_DEG = (-30.0, 30.0)
MAX_PASSES = 20
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,23}$")


@dataclass(frozen=True)
class PassSpec:
    """One weld pass: name, offsets in the seam frame (m: lateral across the groove, vertical
    along the surface normal), work / travel angle shifts (rad), its weave (None: as the scene's
    ``[weave]``, see ``weave_given``) and its schedule (``[schedule]`` then ``[passes.schedule]``;
    ``segments``: its ``[[schedule.segments]]`` entries, keyed by the pass's own segment name
    ``weld_arc<k>``)."""

    name: str
    lateral: float
    vertical: float
    work_shift: float
    travel_shift: float
    weave: Any = None
    weave_given: bool = False
    schedule: WeldSchedule = WeldSchedule()


def read_passes(r: SceneReader, seam_schedule: WeldSchedule,
                read_weave: Callable[[str, dict], Any]) -> tuple[PassSpec, ...]:
    """``[[passes]]`` (none: an empty tuple). ``read_weave(table, d)`` reads a weave table of the
    cell (``[passes.weave]``); ``seam_schedule`` is the scene's ``[schedule]``. InputError naming
    the pass and the key."""
    if "passes" not in r.data:
        return ()
    entries = r.data["passes"]
    if not isinstance(entries, list) or not entries or \
            not all(isinstance(e, dict) for e in entries):
        raise r.fail("passes", "passes must be a non-empty array of tables [[passes]], got "
                     f"{show(entries)}", "passes")
    if len(entries) > MAX_PASSES:
        raise r.fail("passes", f"at most {MAX_PASSES} passes, got {len(entries)}")
    out: list[PassSpec] = []
    seen: set[str] = set()
    for k, e in enumerate(entries, start=1):
        r.check_keys("passes", e, PASS_KEYS)
        name = r.string("passes", e, "name", f"p{k}")
        if not _NAME.match(name):
            raise r.fail("passes", f"pass {k}: name must start with a letter and hold only "
                         f"letters, digits and _ (at most 24), got {show(name)}", "name")
        if name in seen:
            raise r.fail("passes", f"pass {k}: name {show(name)} is given twice", "name")
        seen.add(name)
        weave = None
        if "weave" in e:
            if not isinstance(e["weave"], dict):
                raise r.fail("passes", f"pass {name}: weave must be a table [passes.weave], "
                             f"got {show(e['weave'])}", "weave")
            weave = read_weave("passes.weave", e["weave"])
        sd = e.get("schedule", {})
        if not isinstance(sd, dict):
            raise r.fail("passes", f"pass {name}: schedule must be a table [passes.schedule], "
                         f"got {show(sd)}", "schedule")
        r.check_keys("passes.schedule", sd, PASS_SCHEDULE_KEYS)
        base = segment_values(r, "passes.schedule", sd, seam_schedule.seam)
        prefix = f"{name}_"
        own = {n.removeprefix(prefix): segment_values(r, "schedule.segments", raw, base)
               for n, raw in _segment_entries(r).items() if n.startswith(prefix)}
        out.append(PassSpec(
            name=name,
            lateral=_num(r, e, name, "lateral_mm", OFFSET_MM) * 1e-3,
            vertical=_num(r, e, name, "vertical_mm", OFFSET_MM) * 1e-3,
            work_shift=float(np.deg2rad(_num(r, e, name, "work_angle_shift_deg", SHIFT_DEG))),
            travel_shift=float(np.deg2rad(_num(r, e, name, "travel_angle_shift_deg",
                                               SHIFT_DEG))),
            weave=weave, weave_given="weave" in e,
            schedule=WeldSchedule(seam=base, segments=own)))
    return tuple(out)


def _num(r: SceneReader, e: dict, name: str, key: str, rng: tuple[float, float]) -> float:
    """A number of pass ``name`` (0 when absent) within ``rng``; the message names the pass."""
    try:
        return r.number("passes", e, key, 0.0, lo=rng[0], hi=rng[1])
    except InputError as exc:
        raise InputError(str(exc).replace("[passes] ", f"[passes] pass {name}: ", 1)) from None


def _segment_entries(r: SceneReader) -> dict[str, dict]:
    """The raw ``[[schedule.segments]]`` entries by segment name (validated by the envelope)."""
    segs = r.data.get("schedule", {}).get("segments", []) if isinstance(
        r.data.get("schedule"), dict) else []
    return {s["segment"]: s for s in segs if isinstance(s, dict) and "segment" in s}


def pass_schedules(passes: tuple[PassSpec, ...], arcs: tuple[int, ...]) -> WeldSchedule:
    """The schedule of the whole multi-pass plan: segment ``<pass>_weld_arc<k>`` of every pass
    and arc (its pass's schedule, or that arc's own entry); the seam's is the first pass's."""
    segs: dict[str, ArcSchedule] = {}
    for p in passes:
        for k in arcs:
            segs[f"{p.name}_weld_arc{k}"] = p.schedule.for_segment(f"weld_arc{k}")
    return WeldSchedule(seam=passes[0].schedule.seam, segments=segs)
