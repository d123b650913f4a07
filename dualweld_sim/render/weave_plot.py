"""plots/weave.png: the weave seen in the seam frame, from the simulated torch tip: its offset
across the groove (mm, + left) against its position along the seam (mm: the seam point's arc
length plus the tip's own offset along the tangent), one row per weld arc: the whole arc, and a
close-up of three wavelengths in the stretch of constant speed with the planned tip and the
scene's +-amplitude drawn beside it."""
from __future__ import annotations

import pathlib

import numpy as np
from matplotlib.figure import Figure

from ..checks.process import weave_traces
from .plots import _save


def plot_weave(pd, out_path: pathlib.Path) -> pathlib.Path | None:
    """Draw the weave of a pass (PassData with ``seam_weave``) into out_path; None (nothing
    written) when the pass does not weave."""
    if getattr(pd, "seam_weave", None) is None:
        return None
    sim, plan = weave_traces(pd.geo_sim, pd), weave_traces(pd.geo_plan, pd)
    spec = pd.weave
    fig = Figure(figsize=(11.0, 2.6 * len(sim) + 0.6))
    for r, (ts, tp) in enumerate(zip(sim, plan)):
        ax_all = fig.add_subplot(len(sim), 2, 2 * r + 1)
        ax_zoom = fig.add_subplot(len(sim), 2, 2 * r + 2)
        along_s = (ts.s + ts.x) * 1e3
        along_p = (tp.s + tp.x) * 1e3
        ax_all.plot(along_s, ts.y * 1e3, lw=0.6, color="#1f77b4")
        ax_all.set_title(f"weld arc {ts.arc}: simulated tip in the seam frame", fontsize=9)
        v = np.gradient(ts.s, ts.t)
        steady = np.flatnonzero(np.abs(v - v.max()) <= 1e-6 * v.max())
        L = spec.at_speed(float(v.max())).wavelength
        i0 = steady[0] if len(steady) else 0
        m = (ts.s >= ts.s[i0]) & (ts.s <= ts.s[i0] + 3 * L)
        ax_zoom.plot(along_p[m], tp.y[m] * 1e3, lw=2.5, color="#ff7f0e", alpha=0.45,
                     label="planned tip")
        ax_zoom.plot(along_s[m], ts.y[m] * 1e3, lw=1.0, color="#1f77b4", marker=".", ms=2,
                     label="simulated tip")
        for ax in (ax_all, ax_zoom):
            for sgn in (-1, 1):
                ax.axhline(sgn * spec.amplitude * 1e3, color="red", ls="--", lw=0.8)
            ax.axhline(0.0, color="grey", lw=0.5)
            ax.set_xlabel("along the seam (mm)")
            ax.set_ylabel("across the groove (mm, + left)")
        ax_zoom.set_title(f"three wavelengths ({spec.shape}, A = {spec.amplitude * 1e3:g} mm, "
                          f"L = {L * 1e3:g} mm)", fontsize=9)
        ax_zoom.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return _save(fig, pathlib.Path(out_path))
