"""Static PNG plots of a weld program: joint curves with limits, tool paths, error series.

Uses matplotlib's object API with the Agg canvas (no pyplot, no display, no global state).
Inputs are SI (rad, rad/s, rad/s^2, m, s); the plots show degrees and millimetres like the
paper's figures. Every PNG is written atomically (temporary file + ``os.replace``).
"""
from __future__ import annotations

import contextlib
import logging
import math
import os
import pathlib
import tempfile
from typing import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator
from matplotlib.transforms import blended_transform_factory

from ..errors import InputError
from ..report.atomic import replace_new_file

logger = logging.getLogger(__name__)

Segment = tuple[str, float, float]

_SEGMENT_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2",
                    "#17becf", "#bcbd22")
_LIMIT_STYLE = dict(color="red", linestyle="--", linewidth=1.0)


def _save(fig: Figure, out_path: pathlib.Path, dpi: int = 110) -> pathlib.Path:
    """Write ``fig`` as PNG to ``out_path`` atomically; returns ``out_path``."""
    out_path = pathlib.Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fd, tmp = tempfile.mkstemp(dir=out_path.parent, prefix=f".{out_path.stem}.", suffix=".tmp.png")
    os.close(fd)
    try:
        # zlib level 1: a joint figure encodes in 44 ms of CPU against 66 ms at the default 6,
        # for 79 kB against 69 kB (measured here)
        fig.savefig(tmp, format="png", dpi=dpi, pil_kwargs={"compress_level": 1})
        replace_new_file(tmp, out_path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return out_path


def _grid(n: int) -> tuple[int, int]:
    ncols = min(3, max(n, 1))
    return int(math.ceil(n / ncols)), ncols


def _shade_segments(ax, segments: Sequence[Segment] | None) -> None:
    """Lightly shade the (name, t0, t1) time spans (s) on ``ax``: one collection of full-height
    bands in the segment colours (the names are in the figure's legend, not on the axes)."""
    if not segments:
        return
    trans = blended_transform_factory(ax.transData, ax.transAxes)
    verts = [[(float(t0), 0.0), (float(t1), 0.0), (float(t1), 1.0), (float(t0), 1.0)]
             for _, t0, t1 in segments]
    colours = [_SEGMENT_COLOURS[k % len(_SEGMENT_COLOURS)] for k in range(len(segments))]
    ax.add_collection(PolyCollection(verts, facecolors=colours, alpha=0.12, linewidths=0,
                                     transform=trans, zorder=0), autolim=False)


def _legend_shape(segments: Sequence[Segment] | None, width_in: float) -> tuple[int, int]:
    """(columns, rows) of the segment legend in a figure ``width_in`` inches wide; (0, 0)
    without segments."""
    if not segments:
        return 0, 0
    longest = max(len(str(name)) for name, _, _ in segments)
    col_in = 0.45 + 0.062 * longest  # patch + padding + 7.5 pt characters
    ncol = max(1, min(len(segments), int(width_in // col_in)))
    rows = -(-len(segments) // ncol)
    return -(-len(segments) // rows), rows  # the rows filled evenly


def _segment_legend(fig: Figure, segments: Sequence[Segment], ncol: int, top: float) -> None:
    """The segment names as one legend of patches in the segments' band colours, in ``ncol``
    columns, its top edge at ``top`` (a fraction of the figure height) below the figure's top:
    every name whole and apart, instead of a label squeezed into each band."""
    handles = [Patch(facecolor=_SEGMENT_COLOURS[k % len(_SEGMENT_COLOURS)], alpha=0.35,
                     label=str(name)) for k, (name, _, _) in enumerate(segments)]
    fig.legend(handles=handles, loc="upper center", ncol=ncol, fontsize=7.5, frameon=False,
               bbox_to_anchor=(0.5, 1.0 - top), handlelength=1.2, columnspacing=1.2,
               borderaxespad=0.0)


#: velocity and acceleration axes are zoomed to the data when its peak is below this fraction
#: of the limit (the limit lines then lie outside and the title gives the peak ratio)
ZOOM_BELOW = 0.5


def _y_range(y: np.ndarray, lo: float | None, hi: float | None,
             zoom: bool) -> tuple[float, float, float | None]:
    """The y limits of one joint's axes and the peak ratio |y| / limit (None without a
    finite symmetric limit). ``zoom``: a +-limit quantity whose axes fit the data when its
    peak is below ZOOM_BELOW of the limit; otherwise the axes show data and limits."""
    y = y[np.isfinite(y)]
    ymin, ymax = (float(y.min()), float(y.max())) if y.size else (0.0, 0.0)
    lim = hi if hi is not None and math.isfinite(hi) else None
    ratio = None
    if zoom and lim is not None and lim > 0:
        peak = max(abs(ymin), abs(ymax))
        ratio = peak / lim
        if ratio < ZOOM_BELOW:
            half = max(1.15 * peak, 1e-3 * lim)
            return -half, half, ratio
    for v in (lo, hi):
        if v is not None and math.isfinite(v):
            ymin, ymax = min(ymin, v), max(ymax, v)
    pad = 0.06 * max(ymax - ymin, 1e-9)
    return ymin - pad, ymax + pad, ratio


class _JointGrid:
    """One subplot per joint (3 columns), drawn once and filled in turn with displacement,
    velocity and acceleration: the axes, ticks, segment bands and legend are made once per
    robot, only the curves, limits and labels change between the three PNGs."""

    def __init__(self, t: np.ndarray, n: int, names: Sequence[str],
                 segments: Sequence[Segment] | None):
        nrows, ncols = _grid(n)
        W = 4.0 * ncols
        ncol, rows = _legend_shape(segments, W)
        legend_h = 0.2 * rows + (0.05 if rows else 0.0)
        H = 2.8 * nrows + 0.6 + legend_h
        fig = Figure(figsize=(W, H))
        if rows:
            _segment_legend(fig, segments, ncol, 0.42 / H)
        # a fixed layout (margins in inches) instead of constrained layout: the grid is always
        # the same, and measuring every tick label for the layout cost ~40 % of a figure
        axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True,
                            gridspec_kw=dict(left=0.62 / W, right=1.0 - 0.12 / W,
                                             bottom=0.47 / H, top=1.0 - (0.65 + legend_h) / H,
                                             wspace=0.2, hspace=0.25))
        self.fig, self.n, self.names = fig, n, list(names)
        self.axes, self.curves, self.limits, self.bad = [], [], [], []
        t0, t1 = float(t[0]), float(t[-1])
        for j in range(nrows * ncols):
            ax = axes[j // ncols][j % ncols]
            if j >= n:
                ax.set_visible(False)
                continue
            _shade_segments(ax, segments)
            (curve,) = ax.plot(t, np.zeros_like(t), color="#1f3a93", linewidth=1.2)
            lims = (ax.axhline(0.0, **_LIMIT_STYLE), ax.axhline(0.0, **_LIMIT_STYLE))
            (bad,) = ax.plot([], [], linestyle="none", marker=".", markersize=3, color="red")
            ax.set_xlim(t0 - 0.02 * (t1 - t0), t1 + 0.02 * (t1 - t0))
            ax.yaxis.set_major_locator(MaxNLocator(nbins=5))
            ax.xaxis.set_major_locator(MaxNLocator(nbins=7))
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelsize=7)
            if j // ncols == nrows - 1 or j + ncols >= n:
                ax.set_xlabel("time (s)", fontsize=8)
            self.axes.append(ax)
            self.curves.append(curve)
            self.limits.append(lims)
            self.bad.append(bad)

    def show(self, t: np.ndarray, y: np.ndarray, lo: np.ndarray | None, hi: np.ndarray | None,
             ylabel: str, title: str, zoom: bool) -> Figure:
        """Fill the grid with ``y`` (N, n) and its limits ``lo`` / ``hi`` (n,) or None, in the
        unit named by ``ylabel``; ``zoom`` as in :func:`_y_range`. Returns the figure."""
        for j, ax in enumerate(self.axes):
            yj = y[:, j]
            lo_j = None if lo is None else float(lo[j])
            hi_j = None if hi is None else float(hi[j])
            self.curves[j].set_ydata(yj)
            bad = np.zeros(len(t), dtype=bool)
            for line, v, side in ((self.limits[j][0], lo_j, -1), (self.limits[j][1], hi_j, 1)):
                on = v is not None and math.isfinite(v)
                line.set_visible(on)
                if on:
                    line.set_ydata([v, v])
                    bad |= (yj < v) if side < 0 else (yj > v)
            self.bad[j].set_data(t[bad], yj[bad])
            y0, y1, ratio = _y_range(yj, lo_j, hi_j, zoom)
            ax.set_ylim(y0, y1)
            name = self.names[j] if j < len(self.names) else f"joint {j + 1}"
            if ratio is not None:
                name += f"   (peak {100 * ratio:.2g} % of limit" + \
                    (", limit off scale)" if ratio < ZOOM_BELOW else ")")
            # y given: no automatic title placement (nothing is drawn above the axes)
            ax.set_title(name, fontsize=9, y=1.0)
            ax.set_ylabel(ylabel, fontsize=8)
        # small enough to fit the width (a one-joint figure is 4 in wide): ~0.55 em a character
        size = min(11.0, 0.95 * self.fig.get_figwidth() * 72.0 / (0.55 * max(len(title), 1)))
        self.fig.suptitle(title, fontsize=size, y=1.0 - 0.12 / self.fig.get_figheight())
        return self.fig


def _vec(a, n: int, what: str) -> np.ndarray:
    v = np.asarray(a, dtype=float).reshape(-1)
    if v.shape != (n,):
        raise InputError(f"{what} must have shape ({n},), got {np.shape(a)}")
    return v


def plot_joints(t: np.ndarray, q: np.ndarray, names: list[str], lower: np.ndarray,
                upper: np.ndarray, vmax: np.ndarray, out_dir: pathlib.Path | str, prefix: str,
                title: str, amax: np.ndarray | None = None, *,
                qd: np.ndarray | None = None, qdd: np.ndarray | None = None,
                segments: Sequence[Segment] | None = None) -> list[pathlib.Path]:
    """Joint displacement, velocity and acceleration vs time (like the paper's Figs. 15-17).

    One subplot per joint (2x3 for six joints), limits as dashed red lines (``[lower, upper]``
    for displacement, ``+-vmax`` for velocity, ``+-amax`` for acceleration if given; non-finite
    limits are skipped), samples beyond a limit marked red. The segments are shaded in the
    colours of one legend under the title. A velocity or acceleration whose peak is below
    ZOOM_BELOW of its limit is drawn on an axis zoomed to the data (the limit lines are then
    off scale); each of their subplot titles gives the peak as a percentage of the limit.

    Args:
        t: (N,) times (s), N >= 2, increasing (may be non-uniform).
        q: (N, n) joint positions (rad).
        names: n joint names for the subplot titles.
        lower, upper: (n,) joint range (rad).
        vmax: (n,) speed limits (rad/s).
        out_dir: directory for the PNGs (created if missing).
        prefix: file-name prefix: ``<prefix>_displacement.png``, ``_velocity.png``,
            ``_acceleration.png``.
        title: figure title (the quantity is appended).
        amax: (n,) acceleration limits (rad/s^2), optional.
        qd, qdd: (N, n) velocities (rad/s) / accelerations (rad/s^2); default central finite
            differences (``numpy.gradient``) of ``q`` / ``qd`` over ``t``.
        segments: (name, t0, t1) spans (s), e.g. approach / weld arc 1 / return, shaded lightly.

    Returns:
        The three written paths (displacement, velocity, acceleration).
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[:, None]
    if q.ndim != 2 or q.shape[0] != t.size:
        raise InputError(f"q must have shape (N, n) with N = len(t) = {t.size}, got {q.shape}")
    if t.size < 2:
        raise InputError("plot_joints needs at least 2 samples")
    if np.any(np.diff(t) <= 0):
        raise InputError("t must be strictly increasing")
    n = q.shape[1]
    lower, upper, vmax = _vec(lower, n, "lower"), _vec(upper, n, "upper"), _vec(vmax, n, "vmax")
    amax_v = None if amax is None else _vec(amax, n, "amax")
    if qd is None:
        qd = np.gradient(q, t, axis=0)
    qd = np.asarray(qd, dtype=float).reshape(q.shape)
    if qdd is None:
        qdd = np.gradient(qd, t, axis=0)
    qdd = np.asarray(qdd, dtype=float).reshape(q.shape)

    out_dir = pathlib.Path(out_dir)
    d = np.rad2deg
    jobs = [
        ("displacement", d(q), d(lower), d(upper), "angle (deg)"),
        ("velocity", d(qd), -d(vmax), d(vmax), "velocity (deg/s)"),
        ("acceleration", d(qdd), None if amax_v is None else -d(amax_v),
         None if amax_v is None else d(amax_v), "acceleration (deg/s$^2$)"),
    ]
    grid = _JointGrid(t, n, names, segments)
    paths = []
    for kind, y, lo, hi, ylabel in jobs:
        fig = grid.show(t, y, lo, hi, ylabel, f"{title}: joint {kind}", zoom=kind != "displacement")
        paths.append(_save(fig, out_dir / f"{prefix}_{kind}.png"))
    return paths


def plot_tool_paths(paths: dict[str, np.ndarray], out_path: pathlib.Path | str, title: str, *,
                    scale: float = 1000.0) -> pathlib.Path:
    """3D line plot of tool-end paths with equal axis scaling (like the paper's Fig. 14).

    Args:
        paths: name -> (N, 3) positions (m by default); each drawn as a line, start marked
            with a circle and end with a cross.
        out_path: the PNG to write.
        title: figure title.
        scale: factor from the input unit to the plotted millimetres (1000 for metres; 1 if the
            paths are already in mm).

    Returns:
        ``out_path``.
    """
    fig = tool_paths_figure(paths, title, scale=scale)
    return _save(fig, pathlib.Path(out_path))


def tool_paths_figure(paths: dict[str, np.ndarray], title: str, *,
                      scale: float = 1000.0) -> Figure:
    """The figure of :func:`plot_tool_paths` (same arguments, without the path)."""
    fig = Figure(figsize=(7.5, 6.5))
    fig.subplots_adjust(left=0.0, right=0.95, bottom=0.02, top=0.95)
    ax = fig.add_subplot(projection="3d")
    allp = []
    for k, (name, p) in enumerate(paths.items()):
        p = np.asarray(p, dtype=float) * scale
        if p.ndim != 2 or p.shape[1] != 3:
            raise InputError(f"path {name!r} must have shape (N, 3), got {p.shape}")
        if len(p) == 0:
            continue
        c = _SEGMENT_COLOURS[k % len(_SEGMENT_COLOURS)]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=c, linewidth=1.3, label=str(name))
        ax.scatter(*p[0], color=c, marker="o", s=18)
        ax.scatter(*p[-1], color=c, marker="x", s=22)
        allp.append(p)
    if allp:
        pts = np.concatenate(allp)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre, half = 0.5 * (lo + hi), 0.5 * max(float((hi - lo).max()), 1e-6) * 1.05
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.legend(fontsize=8, loc="upper left")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_title(title)
    return fig


def plot_series(t: np.ndarray, series: dict[str, np.ndarray], out_path: pathlib.Path | str,
                ylabel: str, title: str, logy: bool = False,
                limit: float | None = None) -> pathlib.Path:
    """Line plot of one or more series against time (path errors, deviations, ...).

    Args:
        t: (N,) times (s).
        series: name -> (N,) values, in the unit named by ``ylabel``.
        out_path: the PNG to write.
        ylabel, title: axis label and title.
        logy: logarithmic y axis (non-positive values are masked; falls back to linear with a
            warning if nothing is positive).
        limit: a limit drawn as one dashed red line at ``+limit`` (same unit), optional.

    Lines break across gaps in ``t`` (:func:`break_at_gaps`): where nothing was sampled,
    e.g. between two welds, nothing is drawn.

    Returns:
        ``out_path``.
    """
    fig = series_figure(t, series, ylabel, title, logy=logy, limit=limit)
    return _save(fig, pathlib.Path(out_path))


#: a time step longer than this many times the median step is a gap (nothing sampled there,
#: e.g. the air move between two welds): the series' lines break across it
GAP_FACTOR = 5.0


def break_at_gaps(t: np.ndarray, *ys: np.ndarray) -> tuple[np.ndarray, ...]:
    """``t`` (N,) and each of ``ys`` (N,) with a NaN row inserted after every time step longer
    than GAP_FACTOR x the median step, so a line drawn through them breaks there instead of
    bridging the gap; unchanged with fewer than 3 samples or no gap."""
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.size < 3:
        return (t, *ys)
    dt = np.diff(t)
    gaps = np.flatnonzero(dt > GAP_FACTOR * float(np.median(dt)))
    if gaps.size == 0:
        return (t, *ys)
    out_t = np.insert(t, gaps + 1, np.nan)
    return (out_t, *(np.insert(np.asarray(y, dtype=float), gaps + 1, np.nan) for y in ys))


def series_figure(t: np.ndarray, series: dict[str, np.ndarray], ylabel: str, title: str,
                  logy: bool = False, limit: float | None = None) -> Figure:
    """The figure of :func:`plot_series` (same arguments, without the path)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    fig = Figure(figsize=(8.0, 4.0))
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.12, top=0.92)
    ax = fig.add_subplot()
    any_pos = False
    for k, (name, y) in enumerate(series.items()):
        y = np.asarray(y, dtype=float).reshape(-1)
        if y.shape != t.shape:
            raise InputError(f"series {name!r} has shape {y.shape}, expected {t.shape}")
        any_pos |= bool(np.any(np.isfinite(y) & (y > 0)))
        tb, yb = break_at_gaps(t, y)
        ax.plot(tb, yb, linewidth=1.2, label=str(name),
                color=_SEGMENT_COLOURS[k % len(_SEGMENT_COLOURS)])
    if limit is not None and math.isfinite(limit) and not (logy and limit <= 0):
        ax.axhline(limit, label=f"limit {limit:g}", **_LIMIT_STYLE)
        any_pos |= limit > 0
    if logy:
        if any_pos:
            ax.set_yscale("log", nonpositive="mask")
        else:
            logger.warning("plot_series(%s): no positive values, using a linear axis", title)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    if series or limit is not None:
        ax.legend(fontsize=8)
    return fig
