"""The weld schedule of a scene: ``[schedule]`` for the seam, ``[[schedule.segments]]`` where a
weld segment differs.

    [schedule]
    current_a = 180.0          # welding current (A)
    voltage_v = 22.5           # arc voltage (V)
    wire_feed_m_min = 7.5      # wire feed speed (m/min)
    start_dwell_s = 0.3        # arc on, torch at rest on the seam start, before travel
    crater_dwell_s = 0.5       # arc on, torch at rest on the seam end, after travel (crater fill)

    [[schedule.segments]]
    segment = "weld_arc2"      # a weld segment of the plan (report.json "segments")
    speed_mm_s = 12.0          # travel speed of this segment (default: [weld] speed_mm_s)
    current_a = 170.0          # any key of [schedule] may differ here

The simulation does not model the arc: current, voltage and wire feed are carried to
report.json (``weld_schedule``) and the program export; speed and the dwells are honoured in the
timing (a dwell is its own segment, ``start_dwell_<seg>`` / ``crater_dwell_<seg>``, welding with
the torch at rest). SI inside: A, V, m/s, s.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

from .reader import SceneReader

#: keys of [schedule] (speed_mm_s is [weld]'s, per segment only here)
SCHEDULE_KEYS = {"current_a", "voltage_v", "wire_feed_m_min", "start_dwell_s", "crater_dwell_s",
                 "segments"}
#: keys of one [[schedule.segments]] entry
SEGMENT_KEYS = (SCHEDULE_KEYS - {"segments"}) | {"segment", "speed_mm_s"}
#: documented ranges
CURRENT_A = (1.0, 1000.0)
VOLTAGE_V = (1.0, 100.0)
WIRE_FEED_M_MIN = (0.1, 50.0)
DWELL_S = (0.0, 30.0)
SPEED_MM_S = (0.1, 500.0)


@dataclass(frozen=True)
class ArcSchedule:
    """The schedule of one weld segment: current (A), voltage (V), wire feed (m/s) or None where
    the scene gives none; start and crater dwell (s); speed (m/s) or None for the seam's."""

    current: float | None = None
    voltage: float | None = None
    wire_feed: float | None = None
    start_dwell: float = 0.0
    crater_dwell: float = 0.0
    speed: float | None = None

    def as_dict(self, seam_speed: float | None = None) -> dict:
        """report.json's entry (scene units: A, V, m/min, s, mm/s)."""
        speed = self.speed if self.speed is not None else seam_speed
        return {"current_a": self.current, "voltage_v": self.voltage,
                "wire_feed_m_min": None if self.wire_feed is None else self.wire_feed * 60.0,
                "start_dwell_s": self.start_dwell, "crater_dwell_s": self.crater_dwell,
                "speed_mm_s": None if speed is None else speed * 1e3}


@dataclass(frozen=True)
class WeldSchedule:
    """The seam's schedule and the weld segments' that differ (by segment name)."""

    seam: ArcSchedule = ArcSchedule()
    segments: dict[str, ArcSchedule] = field(default_factory=dict)

    def for_segment(self, name: str) -> ArcSchedule:
        """The schedule of weld segment ``name`` (the seam's unless it has its own)."""
        return self.segments.get(name, self.seam)

    def as_dict(self, names: list[str], seam_speed: float | None = None) -> dict:
        """report.json's ``weld_schedule``: the seam's, then each weld segment's (names)."""
        return {"seam": self.seam.as_dict(seam_speed),
                "segments": [{"segment": n, **self.for_segment(n).as_dict(seam_speed)}
                             for n in names]}


def _values(r: SceneReader, table: str, d: dict, base: ArcSchedule) -> ArcSchedule:
    def num(key, rng, default):
        return r.number(table, d, key, default, lo=rng[0], hi=rng[1]) if key in d else default
    wire = num("wire_feed_m_min", WIRE_FEED_M_MIN, None)
    speed = num("speed_mm_s", SPEED_MM_S, None)
    return replace(base, current=num("current_a", CURRENT_A, base.current),
                   voltage=num("voltage_v", VOLTAGE_V, base.voltage),
                   wire_feed=base.wire_feed if wire is None else wire / 60.0,
                   start_dwell=num("start_dwell_s", DWELL_S, base.start_dwell),
                   crater_dwell=num("crater_dwell_s", DWELL_S, base.crater_dwell),
                   speed=base.speed if speed is None else speed * 1e-3)


#: one schedule table's values over ``base`` (``[passes.schedule]`` reads its pass's with it)
segment_values = _values


def read_schedule(r: SceneReader) -> WeldSchedule:
    """``[schedule]`` and its ``[[schedule.segments]]`` (none: no electrical data, no dwell)."""
    d = r.table("schedule", required=False)
    seam = _values(r, "schedule", d, ArcSchedule())
    segs = d.get("segments", [])
    if not isinstance(segs, list) or not all(isinstance(s, dict) for s in segs):
        raise r.fail("schedule", "segments must be an array of tables [[schedule.segments]]",
                     "segments")
    out: dict[str, ArcSchedule] = {}
    for s in segs:
        r.check_keys("schedule.segments", s, SEGMENT_KEYS)
        name = s.get("segment")
        if not isinstance(name, str) or not name:
            raise r.fail("schedule.segments", "each entry needs segment = \"<weld segment "
                         "name>\" (e.g. \"weld_arc2\", \"weld\")", "segment")
        if name in out:
            raise r.fail("schedule.segments", f"segment {name!r} is given twice", "segment")
        out[name] = _values(r, "schedule.segments", s, seam)
    return WeldSchedule(seam=seam, segments=out)
