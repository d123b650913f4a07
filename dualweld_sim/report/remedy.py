"""The likely remedy of a failed run, named in report.md, report.json (``remedies``) and on
stderr: what to run or which scene key to change.

Rules read the report alone (failed checks, their worst times, the collisions' geom names, the
plan failure's cause); what is cell-specific (how to search a placement, which key moves the
part) comes from the cell kind's optional ``remedy_hints`` mapping, keys:

- ``placement``: how to find a placement of the part in the cell ("{scene}" is replaced by the
  scene file);
- ``table``: what to change when the torch or the robot reaches the positioner table;
- ``floor``: what to change when something reaches the floor.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

#: a check whose worst time is at most this (s) failed in the start pose
START_POSE_S = 0.5

_GENERIC_PLACEMENT = ("move the part or the robots (the placement keys of the scene) until the "
                      "start pose is clear")
_SPEED = ("lower [weld] speed_mm_s, or [motion] transition_speed_fraction for the air moves "
          "(the joint speed is the planned speed over the rated joint speed)")
_ACCEL = ("lengthen the ramps ([weld] ramp_s) or, if the robot allows it, raise "
          "[motion] max_accel_deg_s2")
_TRACKING = ("the simulated torch lags the plan: lower [weld] speed_mm_s or raise [weld] "
             "ramp_s (the servo gains are the robot model's)")
_PLAN_CAUSE = {"reach": "placement", "joint_range": "placement", "singularity": "placement",
               "branch_jump": "placement", "joint_speed": "speed"}


def scene_arg(path) -> str:
    """The scene file as a remedy names it: its file name, as report.md's run information does
    (outputs name no paths, so a run gives the same report wherever it runs)."""
    return Path(path).name


def _hint(hints: Mapping[str, str], key: str, scene_file: str, default: str) -> str:
    return hints.get(key, default).replace("{scene}", scene_file)


def _collision_geoms(report: dict) -> list[tuple[str, str, float]]:
    return [(c["geoms"][0], c["geoms"][1], float(c["time_s"]))
            for c in report.get("metrics", {}).get("collisions", []) or []]


def remedies(report: dict, scene_file: str, hints: Mapping[str, str] | None = None) -> list[str]:
    """The likely remedies (one line each, most likely first, no repeats) of the failed
    checks and the plan failure of ``report`` (report.json's dict); [] when it passed."""
    hints = hints or {}
    out: list[str] = []

    def add(line: str) -> None:
        if line not in out:
            out.append(line)

    placement = _hint(hints, "placement", scene_file, _GENERIC_PLACEMENT)
    failure = report.get("failure")
    if failure:
        kind = _PLAN_CAUSE.get(failure.get("cause", ""), "placement")
        if kind == "speed":
            add(f"{failure['robot']} cannot follow the seam fast enough: {_SPEED}")
        else:
            add(f"{failure['robot']} cannot hold the torch on the seam in {failure['segment']} "
                f"({failure['cause']}): the part sits where the robots cannot weld it; "
                f"{placement}")
    failed = {c["name"]: c for c in report.get("checks", []) if not c["passed"]}
    geoms = _collision_geoms(report)
    touched = [g for a, b, _ in geoms for g in (a, b)]
    if any("positioner/table" in g for g in touched) or any(
            "positioner/table" in c.get("detail", "") for c in failed.values()):
        who = "the torch" if any(g.startswith("torch/") for g in touched) else "the robot"
        add(f"{who} reaches the positioner table: " + _hint(
            hints, "table", scene_file, "raise the part on the table or lift the approach"))
    if any(g == "floor" or g.startswith("floor") for g in touched):
        add("something reaches the floor: " + _hint(hints, "floor", scene_file,
                                                    "raise the part or the robots"))
    geometric = [n for n in failed if n == "collisions" or n.startswith("clearance_")
                 or n == "joint_range"]
    at_start = [n for n in geometric
                if failed[n]["worst_time_s"] is not None
                and float(failed[n]["worst_time_s"]) <= START_POSE_S] + \
        (["collisions"] if any(t <= START_POSE_S for _, _, t in geoms) else [])
    if at_start:
        add(f"{', '.join(sorted(set(at_start)))} fail in the start pose (t = 0): the placement "
            f"does not fit this part; {placement}")
    elif geometric and not failure:
        add(f"{', '.join(geometric)} fail during the pass: {placement}")
    if "joint_speed" in failed:
        add(_SPEED[0].upper() + _SPEED[1:])
    if "joint_acceleration" in failed:
        add(_ACCEL[0].upper() + _ACCEL[1:])
    if "seam_deviation" in failed or "torch_angle_deviation" in failed:
        add(_TRACKING[0].upper() + _TRACKING[1:])
    return out


def remedies_markdown(lines: list[str]) -> list[str]:
    """report.md's section of the remedies (nothing when there are none)."""
    if not lines:
        return []
    return ["## Likely remedy", "", *[f"- {x}" for x in lines], ""]
