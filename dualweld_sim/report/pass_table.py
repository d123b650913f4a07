"""report.md's "Passes" section, from report.json's ``passes`` (``checks/passes.py``)."""
from __future__ import annotations


def passes_markdown(report: dict) -> list[str]:
    """Per pass: its offsets and angles as given and as measured from the planned tip, its
    cycle time (report.json ``cycle_time.passes``) and its checks (no lines for one pass)."""
    passes = report.get("passes")
    if not passes:
        return []
    cycle = {p["name"]: p for p in report.get("cycle_time", {}).get("passes", [])}
    lines = ["", "## Passes", "",
             "| pass | lateral (mm) set / measured | vertical (mm) set / measured | "
             "work angle (deg) set / measured | travel angle (deg) set / measured | "
             "cycle (s) | arc on (s) | checks |", "|---|---|---|---|---|---|---|---|"]
    for p in passes:
        m = p["measured"]
        c = cycle.get(p["name"], {})
        verdict = "pass" if p["passed"] else "**FAIL**: " + ", ".join(p["failed_checks"])
        lines.append(
            f"| {p['name']} | {p['lateral_mm']:.3f} / {m['lateral_mm']:.4f} | "
            f"{p['vertical_mm']:.3f} / {m['vertical_mm']:.4f} | "
            f"{p['work_angle_deg']:.2f} / {m['work_angle_deg']:.4f} | "
            f"{p['travel_angle_deg']:.2f} / {m['travel_angle_deg']:.4f} | "
            f"{c.get('total_s', float('nan')):.2f} | {c.get('arc_on_s', float('nan')):.2f} | "
            f"{verdict} |")
    names = [c["name"] for c in passes[0]["checks"]]
    lines += ["", "| check | " + " | ".join(p["name"] for p in passes) + " |",
              "|---|" + "---|" * len(passes)]
    for n in names:
        cells = []
        for p in passes:
            c = next((x for x in p["checks"] if x["name"] == n), None)
            cells.append("" if c is None else
                         f"{'pass' if c['passed'] else '**FAIL**'} {c['value']:.4g}")
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return lines
