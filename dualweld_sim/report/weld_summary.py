"""What an engineer asks of a pass first: the weld speed, the seam length, the torch angles,
and whether the speed is one arc welding uses.

All read from the plan alone (``planning.plan.Plan``), the same for every cell kind; SI inside,
mm, mm/s and degrees in what it returns (report.json's ``weld``).
"""
from __future__ import annotations

import math

import numpy as np

#: travel speeds arc welding uses (mm/s): about 2 (thick TIG) to 30 (fast mechanised MIG/MAG)
ARC_WELD_SPEED_MM_S = (2.0, 30.0)

#: a step between seam samples longer than this many times the median is a jump between two
#: welded pieces (an air move), not a welded length
_PIECE_GAP = 5.0


def speed_warning(median_mm_s: float, max_mm_s: float | None = None) -> str | None:
    """A warning when a weld speed (mm/s; the median and, if known, the largest) lies outside
    ARC_WELD_SPEED_MM_S, else None."""
    lo, hi = ARC_WELD_SPEED_MM_S
    top = median_mm_s if max_mm_s is None else max_mm_s
    if not (math.isfinite(median_mm_s) and math.isfinite(top)):
        return None
    what = (f"{median_mm_s:.3g} mm/s" if max_mm_s is None or abs(max_mm_s - median_mm_s) <
            0.005 * max(median_mm_s, 1e-9) else f"{median_mm_s:.3g} mm/s (median; up to "
            f"{max_mm_s:.3g})")
    if top > hi:
        return (f"weld speed {what} is above the {lo:g}-{hi:g} mm/s arc welding uses: "
                "no arc lays a bead this fast (a motion study, not a weld program)")
    if median_mm_s < lo:
        return (f"weld speed {what} is below the {lo:g}-{hi:g} mm/s arc welding uses: "
                "the heat input would burn through or pile up the bead")
    return None


def _welded_steps(plan) -> tuple[np.ndarray, np.ndarray]:
    """Lengths (m) and durations (s) of the steps between consecutive seam samples that are
    welded, i.e. within one piece (a jump between pieces is left out)."""
    p = np.asarray(plan.seam_p, dtype=float)
    ts = np.asarray(plan.seam_time, dtype=float)
    if len(p) < 2:
        return np.zeros(0), np.zeros(0)
    ds = np.linalg.norm(np.diff(p, axis=0), axis=1)
    dt = np.diff(ts)
    med = float(np.median(dt[dt > 0])) if np.any(dt > 0) else 0.0
    keep = (dt > 0) & (dt <= _PIECE_GAP * med)
    return ds[keep], dt[keep]


def torch_angles_deg(T_S_T1: np.ndarray) -> dict[str, float]:
    """The set torch axis (T1's z, the wire direction) against the seam frame S (x tangent,
    z surface normal), in degrees: its angle from straight down onto the seam (``-z_S``), its
    lean along the travel direction (``travel`` = asin(a . x_S), + pushing ahead) and the turn
    of the rest about the tangent (``work`` = atan2(a . y_S, -a . z_S)): the travel angle
    applied first, then the work angle, as ``planning.downhand.TorchAngles`` sets them."""
    a = np.asarray(T_S_T1, dtype=float)[:3, 2]
    a = a / np.linalg.norm(a)
    return {"from_normal": float(np.rad2deg(np.arccos(np.clip(-a[2], -1.0, 1.0)))),
            "travel": float(np.rad2deg(np.arcsin(np.clip(a[0], -1.0, 1.0)))),
            "work": float(np.rad2deg(np.arctan2(a[1], -a[2])))}


def weld_summary(plan) -> dict:
    """report.json's ``weld``: the welded seam length (mm, over all pieces), the weld speed
    along the seam (mm/s: median, min and max over the welded steps, ramps included in
    min), the torch angles (deg) and the warnings (a list of strings)."""
    ds, dt = _welded_steps(plan)
    out: dict = {"seam_length_mm": float(ds.sum() * 1e3)}
    warnings: list[str] = []
    if ds.size:
        v = ds / dt * 1e3
        out["speed_mm_s"] = {"median": float(np.median(v)), "min": float(v.min()),
                             "max": float(v.max())}
        w = speed_warning(out["speed_mm_s"]["median"], out["speed_mm_s"]["max"])
        if w:
            warnings.append(w)
    out["torch_deg"] = torch_angles_deg(plan.T_S_T1)
    out["warnings"] = warnings
    return out


def weld_markdown(weld: dict) -> list[str]:
    """report.md's lines of ``weld`` (weld_summary's dict), to go first."""
    lines = []
    sp = weld.get("speed_mm_s")
    if sp:
        top = "" if sp["max"] - sp["median"] < 0.005 * sp["max"] else f", max {sp['max']:.3g}"
        lines.append(f"- weld speed: {sp['median']:.3g} mm/s along the seam (median{top})")
    lines.append(f"- seam length welded: {weld['seam_length_mm']:.1f} mm")
    ta = weld.get("torch_deg")
    if ta:
        ta = {k: round(v, 1) + 0.0 for k, v in ta.items()}  # no "-0.0"
        lines.append(f"- torch axis: {ta['from_normal']:.1f} deg from the seam normal (travel "
                     f"{ta['travel']:+.1f} deg, push +; work {ta['work']:+.1f} deg)")
    for w in weld.get("warnings", []):
        lines.append(f"- **warning:** {w}")
    return lines
