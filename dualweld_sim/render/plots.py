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
from matplotlib.figure import Figure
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
        fig.savefig(tmp, format="png", dpi=dpi)
        replace_new_file(tmp, out_path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return out_path


def _shade_segments(ax, segments: Sequence[Segment] | None, label: bool) -> None:
    """Lightly shade the (name, t0, t1) time spans (s) on ``ax``; name them if ``label``."""
    if not segments:
        return
    trans = blended_transform_factory(ax.transData, ax.transAxes)
    for k, (name, t0, t1) in enumerate(segments):
        c = _SEGMENT_COLOURS[k % len(_SEGMENT_COLOURS)]
        ax.axvspan(float(t0), float(t1), color=c, alpha=0.10, linewidth=0, zorder=0)
        if label:
            ax.text(0.5 * (float(t0) + float(t1)), 0.98, str(name), transform=trans,
                    ha="center", va="top", fontsize=6.5, color=c, clip_on=True,
                    bbox=dict(facecolor="white", alpha=0.75, edgecolor="none", pad=0.6))


def _grid(n: int) -> tuple[int, int]:
    ncols = min(3, max(n, 1))
    return int(math.ceil(n / ncols)), ncols


def _joint_figure(t: np.ndarray, y: np.ndarray, names: Sequence[str], lo: np.ndarray | None,
                  hi: np.ndarray | None, ylabel: str, title: str,
                  segments: Sequence[Segment] | None) -> Figure:
    n = y.shape[1]
    nrows, ncols = _grid(n)
    W, H = 4.0 * ncols, 2.8 * nrows + 0.6
    # a fixed layout (margins in inches) instead of constrained layout: the grid is always the
    # same, and measuring every tick label for the layout cost ~40 % of the time of a figure
    fig = Figure(figsize=(W, H))
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True,
                        gridspec_kw=dict(left=0.62 / W, right=1.0 - 0.12 / W, bottom=0.47 / H,
                                         top=1.0 - 0.65 / H, wspace=0.2, hspace=0.22))
    for j in range(nrows * ncols):
        ax = axes[j // ncols][j % ncols]
        if j >= n:
            ax.set_visible(False)
            continue
        _shade_segments(ax, segments, label=(j // ncols == 0))
        ax.plot(t, y[:, j], color="#1f3a93", linewidth=1.2)
        bad = np.zeros(len(t), dtype=bool)
        if lo is not None and math.isfinite(lo[j]):
            ax.axhline(lo[j], **_LIMIT_STYLE)
            bad |= y[:, j] < lo[j]
        if hi is not None and math.isfinite(hi[j]):
            ax.axhline(hi[j], **_LIMIT_STYLE)
            bad |= y[:, j] > hi[j]
        if bad.any():
            ax.plot(t[bad], y[bad, j], linestyle="none", marker=".", markersize=3, color="red")
        # y given: no automatic title placement (nothing is drawn above the axes)
        ax.set_title(str(names[j]) if j < len(names) else f"joint {j + 1}", fontsize=9, y=1.0)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
        if j // ncols == nrows - 1 or j + ncols >= n:
            ax.set_xlabel("time (s)", fontsize=8)
    fig.suptitle(title, fontsize=11)
    return fig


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
    limits are skipped), samples beyond a limit marked red.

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
    paths = []
    for kind, y, lo, hi, ylabel in jobs:
        fig = _joint_figure(t, y, names, lo, hi, ylabel, f"{title}: joint {kind}", segments)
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
    fig = Figure(figsize=(7.5, 6.5), layout="constrained")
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
    return _save(fig, pathlib.Path(out_path))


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

    Returns:
        ``out_path``.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    fig = Figure(figsize=(8.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    any_pos = False
    for k, (name, y) in enumerate(series.items()):
        y = np.asarray(y, dtype=float).reshape(-1)
        if y.shape != t.shape:
            raise InputError(f"series {name!r} has shape {y.shape}, expected {t.shape}")
        any_pos |= bool(np.any(np.isfinite(y) & (y > 0)))
        ax.plot(t, y, linewidth=1.2, label=str(name),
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
    return _save(fig, pathlib.Path(out_path))
