"""report.json and report.md: the checks, the metrics and the joints of a run."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..checks.check import Check
from .cycle_table import cycle_markdown
from .pass_table import passes_markdown
from .remedy import remedies_markdown
from .weld_summary import weld_markdown


def _clean(x: Any) -> Any:
    """JSON-safe copy: floats rounded to 9 significant digits, inf/nan as strings."""
    if isinstance(x, float):
        if math.isnan(x) or math.isinf(x):
            return str(x)
        return float(f"{x:.9g}")
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if hasattr(x, "item"):
        return _clean(x.item())
    return x


def build_report(scene_name: str, checks: list[Check], metrics: dict, joints: list[dict],
                 extra: dict | None = None) -> dict:
    """The report.json object; ``passed`` is True only if every check passed."""
    rep = {
        "scene": scene_name,
        "passed": all(c.passed for c in checks),
        "failed_checks": [c.name for c in checks if not c.passed],
        "checks": [c.as_dict() for c in checks],
        "metrics": metrics,
        "joints": joints,
    }
    if extra:
        rep.update(extra)
    return _clean(rep)


def report_json(report: dict) -> str:
    return json.dumps(report, indent=2, sort_keys=False) + "\n"


def _g(v) -> str:
    """A check's value or limit for the table: 6 significant digits, or as stored when it is
    not a finite number (report.json keeps inf and NaN as strings)."""
    return f"{v:.6g}" if isinstance(v, (int, float)) else str(v)


def report_markdown(report: dict, run_info: dict[str, str] | None = None) -> str:
    """A human-readable summary of report.json."""
    ok = "PASSED" if report["passed"] else "FAILED"
    lines = [f"# dualweld run: {report['scene']} — {ok}", ""]
    if "weld" in report:  # what an engineer asks first
        lines += ["## Weld", "", *weld_markdown(report["weld"]), ""]
    lines += remedies_markdown(report.get("remedies", []))
    if run_info:
        if "weld" in report or report.get("remedies"):
            lines += ["## Run", ""]
        for k, v in run_info.items():
            lines.append(f"- {k}: {v}")
        lines.append("")
    lines += ["## Checks", "", "| check | result | value | limit | unit | worst at (s) | detail |",
              "|---|---|---|---|---|---|---|"]
    for c in report["checks"]:
        t = "" if c["worst_time_s"] is None else f"{c['worst_time_s']:.2f}"
        lines.append(f"| {c['name']} | {'pass' if c['passed'] else '**FAIL**'} | "
                     f"{_g(c['value'])} | {_g(c['limit'])} | {c['unit']} | {t} | "
                     f"{c['detail']} |")
    lines += passes_markdown(report)
    lines += ["", "## Metrics", ""]
    for k, v in report["metrics"].items():
        if k == "collisions":
            lines.append(f"- collisions: {len(v)}")
            for c in v[:20]:
                lines.append(f"  - {c['geoms'][0]} / {c['geoms'][1]} at {c['time_s']:.3f} s, "
                             f"depth {c['depth_mm']:.2f} mm")
        elif isinstance(v, float):
            lines.append(f"- {k}: {v:.6g}")
        else:
            lines.append(f"- {k}: {v}")
    if "segments" in report:
        lines += ["", "## Segments", "", "| segment | from (s) | to (s) |", "|---|---|---|"]
        for s in report["segments"]:
            lines.append(f"| {s['name']} | {s['t0']:.2f} | {s['t1']:.2f} |")
    lines += cycle_markdown(report)
    return "\n".join(lines) + "\n"


def write_report(out: Path, report: dict, run_info: dict[str, str] | None = None) -> None:
    (out / "report.json").write_text(report_json(report), encoding="utf-8")
    (out / "report.md").write_text(report_markdown(report, run_info), encoding="utf-8")
