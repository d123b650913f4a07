"""report.md's "Cycle time" section, from report.json's ``cycle_time`` (``planning/cycle.py``)."""
from __future__ import annotations


def cycle_markdown(report: dict) -> list[str]:
    """report.md's "Cycle time" section from report.json's ``cycle_time`` (no lines without)."""
    c = report.get("cycle_time")
    if not c:
        return []
    lines = ["", "## Cycle time", "",
             "| | total (s) | arc on (s) | travel (s) | dwell (s) | air moves (s) |",
             "|---|---|---|---|---|---|"]
    rows = [("whole run", c)] + ([(p["name"], p) for p in c["passes"]]
                                 if len(c["passes"]) > 1 else [])
    for name, x in rows:
        lines.append(f"| {name} | {x['total_s']:.2f} | {x['arc_on_s']:.2f} | "
                     f"{x['travel_s']:.2f} | {x['dwell_s']:.2f} | {x['air_s']:.2f} |")
    lines += ["", "| segment | pass | kind | duration (s) |", "|---|---|---|---|"]
    for s in c["segments"]:
        lines.append(f"| {s['name']} | {s['pass']} | {s['kind']} | {s['duration_s']:.2f} |")
    return lines
