"""Checks of a multi-pass plan (``Plan.passes``, ``planning.passes.PassLayout``): each pass's
offset and torch angles measured from the planned torch tip (the common checks per pass:
``checks/pass_report.py``).

The measurement reads the planned geometry (MuJoCo's kinematics of the planned joints:
``PassData.geo_plan``, the torch tip site and the work frame) and the seam model's own point
and frame at each welded sample's arc length. The tip in the seam frame S, less the planned
weave along the pass's lateral direction l_S, is solved for ``lateral * l_S + vertical *
z_S``; what is left (along the seam, or off that plane) counts as error too. SI inside; the
report in mm and deg.
"""
from __future__ import annotations

import numpy as np

from .check import Check

#: the pass-offset check's limit (m): the planned tip within this of the scene's offsets
PASS_OFFSET_TOL = 1e-5


def _seam_frames(lay, idx: np.ndarray) -> np.ndarray:
    """The seam model's rotations (K, 3, 3) (x tangent, y = n x t, z normal) at samples idx."""
    t, n = lay.seam_t[idx], lay.seam_n[idx]
    return np.stack([t, np.cross(n, t), n], axis=-1)


def measured_offsets(pd) -> dict[str, np.ndarray]:
    """Per welded sample (K,): its pass, the lateral and vertical offset (m) of the planned tip
    from the seam, the residual (m) off ``lateral * l_S + vertical * z_S``, and the torch's work
    and travel angles (rad) measured in the seam frame (``TorchAngles``: axis = (sin travel,
    cos travel sin work, -cos travel cos work))."""
    lay = pd.passes
    w = pd.weld_index >= 0
    idx = pd.weld_index[w]
    k = lay.pass_of[idx]
    R_u = pd.geo_plan.T_u[w, :3, :3]
    tip_u = np.einsum("nji,nj->ni", R_u, pd.geo_plan.tip[w] - pd.geo_plan.T_u[w, :3, 3])
    R_S = _seam_frames(lay, idx)
    d = np.einsum("nji,nj->ni", R_S, tip_u - lay.seam_p[idx])      # tip - seam, in S
    lat = lay.lateral_S[k]
    # the weave planned there: x along the seam's tangent (e_x in S), y across (l_S)
    d = d - lay.weave[idx][:, 1:2] * lat - lay.weave[idx][:, 0:1] * np.array([1.0, 0.0, 0.0])
    # solve d = a * lat + b * e_z (lat and e_z both normal to the travel direction)
    A = np.stack([lat, np.broadcast_to([0.0, 0.0, 1.0], lat.shape)], axis=-1)   # (K, 3, 2)
    c = np.linalg.solve(np.einsum("nji,njk->nik", A, A),
                        np.einsum("nji,nj->ni", A, d)[..., None])[..., 0]
    resid = np.linalg.norm(d - np.einsum("nij,nj->ni", A, c), axis=1)
    axis_S = np.einsum("nji,nj->ni", R_S, np.einsum("nji,nj->ni", R_u, pd.geo_plan.axis[w]))
    travel = np.arcsin(np.clip(axis_S[:, 0], -1.0, 1.0))
    work = np.arctan2(axis_S[:, 1], -axis_S[:, 2])
    return {"pass": k, "lateral": c[:, 0], "vertical": c[:, 1], "residual": resid,
            "work": work, "travel": travel, "t": pd.t[w]}


def pass_offset_check(pd) -> tuple[Check, dict]:
    """``pass_offset``: the largest distance (mm) of the planned tip's measured offsets from the
    scene's over every pass, within PASS_OFFSET_TOL; the metric
    ``max_pass_offset_error_mm``."""
    m = measured_offsets(pd)
    lay = pd.passes
    goal = lay.offsets[m["pass"]]
    err = np.maximum(np.maximum(np.abs(m["lateral"] - goal[:, 0]),
                                np.abs(m["vertical"] - goal[:, 1])), m["residual"])
    if not err.size:
        return Check("pass_offset", True, 0.0, PASS_OFFSET_TOL * 1e3, "mm", None,
                     "no welded samples"), {"max_pass_offset_error_mm": 0.0}
    i = int(np.argmax(err))
    name = lay.names[int(m["pass"][i])]
    chk = Check("pass_offset", bool(err[i] <= PASS_OFFSET_TOL), float(err[i]) * 1e3,
                PASS_OFFSET_TOL * 1e3, "mm", float(m["t"][i]),
                f"planned tip vs each pass's lateral / vertical offset in the seam frame "
                f"(worst: pass {name})")
    return chk, {"max_pass_offset_error_mm": float(err[i]) * 1e3}
