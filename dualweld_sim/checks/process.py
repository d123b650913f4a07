"""Checks of the weld process along the seam, measured from the geometry of the planned and the
simulated pass: the torch's work and travel angles against the angle table, and the weave
(amplitude, wavelength, dwells) seen in the seam frame. Each applies only when the plan has
the table or the weave (``Plan.seam_table_angles``, ``Plan.seam_weave``). SI inside, degrees
and millimetres in the Check values as their units say.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .check import Check

#: the torch's work and travel angles must meet the table within this (rad), planned and
#: simulated
ANGLE_TABLE_TOL = np.deg2rad(0.01)
#: measured weave amplitude and wavelength within this fraction of the scene's
WEAVE_REL_TOL = 0.02


def torch_axis_angles(axis_S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(work, travel) (N,) rad of torch axes (N, 3) given in the seam frame (x tangent, z
    normal): travel = asin(a . x_S), work = atan2(a . y_S, -a . z_S), the inverse of
    ``planning.downhand.TorchAngles`` (travel applied first, then work)."""
    a = np.asarray(axis_S, float)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    return np.arctan2(a[..., 1], -a[..., 2]), np.arcsin(np.clip(a[..., 0], -1.0, 1.0))


def seam_frames_world(geo, pd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At welding samples: the seam frame rotations (W, 3, 3) in the world (x tangent, z
    normal, through the part's pose in ``geo``), the seam sample index (W,) and the times."""
    w = pd.weld_index >= 0
    idx = pd.weld_index[w]
    R_u = geo.T_u[w][:, :3, :3]
    t = np.einsum("nij,nj->ni", R_u, pd.seam_t[idx])
    n = np.einsum("nij,nj->ni", R_u, pd.seam_n[idx])
    return np.stack([t, np.cross(n, t), n], axis=-1), idx, pd.t[w]


def measured_angles(geo, pd) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """At welding samples: times, the seam sample index and the torch's work and travel angles
    (rad) measured from the torch axis of ``geo`` in the seam frame."""
    R_S, idx, tw = seam_frames_world(geo, pd)
    w = pd.weld_index >= 0
    a_S = np.einsum("nji,nj->ni", R_S, geo.axis[w])
    work, travel = torch_axis_angles(a_S)
    return tw, idx, work, travel


def angle_table_checks(pd, limits) -> tuple[list[Check], dict]:
    """``torch_angle_table`` and ``torch_angle_table_simulated``: the planned and the simulated
    torch's work and travel angles, measured from its axis in the seam frame, against the
    table at every welding sample (within ANGLE_TABLE_TOL)."""
    if getattr(pd, "seam_table_angles", None) is None:
        return [], {}
    out, metrics = [], {}
    for geo, name, tol in ((pd.geo_plan, "torch_angle_table", ANGLE_TABLE_TOL),
                           (pd.geo_sim, "torch_angle_table_simulated", ANGLE_TABLE_TOL)):
        tw, idx, work, travel = measured_angles(geo, pd)
        table = pd.seam_table_angles[idx]
        err = np.maximum(np.abs(work - table[:, 0]), np.abs(travel - table[:, 1]))
        which = "planned" if geo is pd.geo_plan else "simulated"
        i = int(np.argmax(err)) if err.size else 0
        out.append(Check(name, bool(err.max(initial=0.0) <= tol + 1e-15),
                         float(np.rad2deg(err.max(initial=0.0))), float(np.rad2deg(tol)), "deg",
                         float(tw[i]) if err.size else None,
                         f"{which} torch work / travel angle vs [weld.angle_table] "
                         f"(table {np.rad2deg(table[i, 0]):.3f} / {np.rad2deg(table[i, 1]):.3f} "
                         f"deg there)" if err.size else "no welding samples"))
        metrics[f"max_angle_table_error_{which}_deg"] = float(np.rad2deg(err.max(initial=0.0)))
        if which == "planned":
            metrics["angle_table_work_deg_range"] = [float(np.rad2deg(table[:, 0].min())),
                                                     float(np.rad2deg(table[:, 0].max()))]
            metrics["angle_table_travel_deg_range"] = [float(np.rad2deg(table[:, 1].min())),
                                                       float(np.rad2deg(table[:, 1].max()))]
    return out, metrics


@dataclass(frozen=True)
class WeaveTrace:
    """The tip seen in the seam frame over one weld arc: time (K,) s, arc length along the
    seam s (K,) m, lateral offset y (K,) m (+ left, along the weave's direction), the offset
    along the seam normal z (K,) m and along its tangent x (K,) m, from the seam point."""

    arc: int
    t: np.ndarray
    s: np.ndarray
    y: np.ndarray
    z: np.ndarray
    x: np.ndarray


def weave_traces(geo, pd) -> list[WeaveTrace]:
    """The tip of ``geo`` in the seam frame per weld segment: subtract the seam centre line
    (the woven seam point minus its weave offset) and project on the weave direction."""
    if getattr(pd, "seam_weave", None) is None:
        return []
    w = np.flatnonzero(pd.weld_index >= 0)
    idx = pd.weld_index[w]
    T_u = geo.T_u[w]
    xy = np.asarray(pd.seam_weave)[idx]
    xy = np.stack([np.zeros_like(xy), xy], -1) if xy.ndim == 1 else xy
    centre = pd.seam_p[idx] - xy[:, 1:2] * pd.seam_lateral[idx] - xy[:, 0:1] * pd.seam_t[idx]
    tip_u = np.einsum("nji,nj->ni", T_u[:, :3, :3], geo.tip[w] - T_u[:, :3, 3])
    d = tip_u - centre
    y = np.einsum("ni,ni->n", d, pd.seam_lateral[idx])
    z = np.einsum("ni,ni->n", d, pd.seam_n[idx])
    x = np.einsum("ni,ni->n", d, pd.seam_t[idx])
    # arcs: the seam arc length restarts at 0
    starts = np.flatnonzero(np.diff(pd.seam_s[idx]) < 0) + 1
    out = []
    for k, m in enumerate(np.split(np.arange(len(w)), starts)):
        out.append(WeaveTrace(k + 1, pd.t[w][m], pd.seam_s[idx][m], y[m], z[m], x[m]))
    return out


@dataclass(frozen=True)
class WeaveMeasure:
    """What one arc's trace measures (m, s): amplitude, mean wavelength (spacing of the upward
    crossings of half the amplitude), the dwell times at the left edge, the right edge and the centre (each
    (P,) s, in the constant-speed stretch) and the weave as planned (``weave.Weave``)."""

    amplitude: float
    wavelength: float
    left: np.ndarray
    right: np.ndarray
    centre: np.ndarray


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges [i, j) where mask is true."""
    d = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def measure_weave(tr: WeaveTrace, amplitude: float, band: float,
                  sweep_band: tuple[float, float] = (0.0, 0.0)) -> WeaveMeasure:
    """Amplitude (the largest |y|), wavelength and dwells of a trace: a sample is at the left
    (right) edge when y is within ``band`` (m) of +A (-A) and at the centre when |y| < band;
    a dwell is the time of a run of such samples less the time the sweeps into and out of it
    spend within the band by their shape (``sweep_band``: the lengths (m) of a sweep within
    the band of its edge and of the centre, ``Weave.band_lengths``, at the steady speed);
    dwells are counted only in the stretch of constant travel speed (the ramps are left out:
    there a dwell is a length)."""
    y, t, s = tr.y, tr.t, tr.s
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    v = np.gradient(s, t) if len(t) > 1 else np.zeros_like(s)
    vmax = float(np.max(v)) if len(v) else 0.0
    steady = np.abs(v - vmax) <= 1e-6 * max(vmax, 1e-12)
    A = float(np.max(np.abs(y))) if len(y) else 0.0

    def dwells(mask: np.ndarray, extra: float) -> np.ndarray:
        out = []
        for i, j in _runs(mask):
            if i > 0 and j < len(mask) and steady[max(i - 1, 0):j + 1].all():
                out.append((j - i) * dt - 2.0 * extra / max(vmax, 1e-12))
        return np.array(out)

    left = y > amplitude - band
    right = y < -amplitude + band
    centre = np.abs(y) < band
    e_edge, e_centre = sweep_band
    # the wavelength: the spacing in arc length of the tip's upward crossings of y = A/2 (once
    # a period for every shape; the edges themselves may fall between samples, e.g. a
    # triangle's vertex without a dwell), interpolated between samples; in the steady stretch
    # when it holds three of them
    up = np.flatnonzero((y[:-1] < 0.5 * A) & (y[1:] >= 0.5 * A))
    f = (0.5 * A - y[up]) / np.maximum(y[up + 1] - y[up], 1e-300)
    arrivals = s[up] + f * (s[up + 1] - s[up])
    in_steady = steady[up] & steady[up + 1]
    if np.count_nonzero(in_steady) > 2:
        arrivals = arrivals[in_steady]
    L = float(np.mean(np.diff(arrivals))) if len(arrivals) > 2 else float("nan")
    return WeaveMeasure(A, L, dwells(left, e_edge), dwells(right, e_edge),
                        dwells(centre, e_centre))


#: the edge / centre band of the dwell measurement: the simulated tip's lateral tracking error
#: (its largest distance from the planned tip across the groove, in the same arc) plus this (m)
WEAVE_BAND_FLOOR = 1e-6


def weave_checks(pd) -> tuple[list[Check], dict, list[WeaveTrace]]:
    """``weave_amplitude``, ``weave_wavelength`` (within WEAVE_REL_TOL of the scene's) and
    ``weave_dwell`` (each dwell within one sample of the scene's), measured from the SIMULATED
    torch tip in the seam frame, and the simulated traces (for the plot). A sample counts as at
    an edge (the centre) when within a band of +-A (0): the simulated tip's lateral tracking
    error in that arc plus WEAVE_BAND_FLOOR (the measurement cannot resolve less)."""
    if getattr(pd, "seam_weave", None) is None:
        return [], {}, []
    traces = weave_traces(pd.geo_sim, pd)
    planned = weave_traces(pd.geo_plan, pd)
    spec = pd.weave
    dt = float(pd.t[1] - pd.t[0])
    checks, metrics = [], {"weave": []}
    worst = {"amp": (0.0, None), "len": (0.0, None), "dwell": (0.0, None, "")}
    for tr, tp in zip(traces, planned):
        v = float(np.max(np.gradient(tr.s, tr.t)))
        want = spec.at_speed(v)
        band = float(np.max(np.abs(tr.y - tp.y))) + WEAVE_BAND_FLOOR
        m = measure_weave(tr, spec.amplitude, band, want.band_lengths(band))
        e_amp = abs(m.amplitude - want.amplitude) / want.amplitude
        e_len = abs(m.wavelength - want.wavelength) / want.wavelength \
            if np.isfinite(m.wavelength) else np.inf
        if e_amp >= worst["amp"][0]:
            worst["amp"] = (e_amp, float(tr.t[int(np.argmax(np.abs(tr.y)))]))
        if e_len >= worst["len"][0]:
            worst["len"] = (e_len, float(tr.t[0]))
        arc_m = {"arc": tr.arc, "amplitude_mm": m.amplitude * 1e3,
                 "wavelength_mm": m.wavelength * 1e3, "speed_mm_s": v * 1e3,
                 "band_mm": band * 1e3, "planned_amplitude_mm": float(np.abs(tp.y).max()) * 1e3}
        for name, got, goal in (("left", m.left, spec.dwell_left),
                                ("right", m.right, spec.dwell_right),
                                ("centre", m.centre, spec.dwell_centre)):
            if goal > 0 and len(got):
                # a zero-length sweep's crossing of the centre is no dwell: only runs longer
                # than half the set dwell count as the dwell (the others are crossings)
                got = got[got > 0.5 * goal] if name == "centre" else got
                e = float(np.max(np.abs(got - goal)))
                arc_m[f"dwell_{name}_s"] = [float(got.min()), float(got.max())]
                if e >= worst["dwell"][0]:
                    worst["dwell"] = (e, float(tr.t[0]), name)
            elif goal > 0:  # a dwell asked for and never seen
                worst["dwell"] = (np.inf, float(tr.t[0]), name)
        metrics["weave"].append(arc_m)
    ea, ta = worst["amp"]
    el, tl = worst["len"]
    ed, td, which = worst["dwell"]
    checks.append(Check("weave_amplitude", bool(ea <= WEAVE_REL_TOL), ea, WEAVE_REL_TOL, "ratio",
                        ta, f"simulated tip in the seam frame, |measured / {spec.amplitude * 1e3:g}"
                        f" mm - 1|"))
    checks.append(Check("weave_wavelength", bool(el <= WEAVE_REL_TOL), el, WEAVE_REL_TOL,
                        "ratio", tl, "simulated tip in the seam frame, spacing of its upward "
                        "crossings of half the amplitude against the scene's wavelength"))
    checks.append(Check("weave_dwell", bool(ed <= dt * (1 + 1e-9)), ed, dt, "s", td,
                        f"simulated tip at the edges / centre: worst |measured - set| dwell"
                        f"{f' ({which})' if which else ''}, within one sample"))
    return checks, metrics, traces
