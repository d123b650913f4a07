"""report.json's ``passes``: each pass of a multi-pass plan with its offsets and angles, set and
measured (``checks/passes.py``), and the common checks (``checks/evaluate.py``) over its samples.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .evaluate import evaluate
from .passes import measured_offsets


def _slice_geo(geo, i0: int, i1: int):
    return replace(geo, tip=geo.tip[i0:i1], axis=geo.axis[i0:i1], T_u=geo.T_u[i0:i1],
                   clearance={c: v[i0:i1] for c, v in geo.clearance.items()},
                   closest={c: v[i0:i1] for c, v in geo.closest.items()})


def pass_report(pd, plan, limits, contacts, warnings) -> list[dict]:
    """report.json's ``passes``: per pass its offsets and angles as given and as measured from
    the planned tip (mean over its welded samples; the worst offset error), and the common
    checks over the pass's samples (its segments' span; ``mujoco_warnings`` only for the
    whole run)."""
    lay = pd.passes
    m = measured_offsets(pd)
    out = []
    for k, name in enumerate(lay.names):
        segs = [s for s in plan.segments if s.pass_name == name]
        i0, i1 = segs[0].i0, segs[-1].i1 + 1
        t0, t1 = plan.t[i0], plan.t[i1 - 1]
        sub = replace(pd, t=pd.t[i0:i1], q_plan=pd.q_plan[i0:i1], q_sim=pd.q_sim[i0:i1],
                      geo_plan=_slice_geo(pd.geo_plan, i0, i1),
                      geo_sim=_slice_geo(pd.geo_sim, i0, i1),
                      weld_index=pd.weld_index[i0:i1])
        mine = [c for c in contacts if t0 - 1e-9 <= c.time <= t1 + 1e-9]
        checks, _ = evaluate(sub, limits, mine, {}, None)
        checks = [c for c in checks if c.name != "mujoco_warnings"]
        sel = m["pass"] == k
        lat, vert = m["lateral"][sel], m["vertical"][sel]
        err = np.maximum(np.abs(lat - lay.offsets[k, 0]), np.abs(vert - lay.offsets[k, 1]))
        err = np.maximum(err, m["residual"][sel])
        mean = (lambda a: float(np.mean(a)) if a.size else float("nan"))
        out.append({
            "name": name, "t0": float(t0), "t1": float(t1),
            "lateral_mm": float(lay.offsets[k, 0] * 1e3),
            "vertical_mm": float(lay.offsets[k, 1] * 1e3),
            "work_angle_deg": float(np.rad2deg(lay.angles[k, 0])),
            "travel_angle_deg": float(np.rad2deg(lay.angles[k, 1])),
            "measured": {"lateral_mm": mean(lat) * 1e3, "vertical_mm": mean(vert) * 1e3,
                         "max_offset_error_mm": float(err.max()) * 1e3 if err.size else 0.0,
                         "work_angle_deg": float(np.rad2deg(mean(m["work"][sel]))),
                         "travel_angle_deg": float(np.rad2deg(mean(m["travel"][sel])))},
            "passed": all(c.passed for c in checks),
            "failed_checks": [c.name for c in checks if not c.passed],
            "checks": [c.as_dict() for c in checks]})
    return out
