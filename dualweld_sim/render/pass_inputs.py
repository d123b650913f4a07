"""What a rendered pass shows, grouped: the frames (times and joints), the bead path and the
overlay text. Each group checks itself when made; ``checked`` checks it against the pass
(the model's joint count, the number of frames).

Units: lengths in metres, times in seconds, joint positions in MuJoCo's qpos units (rad / m).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import mujoco
import numpy as np

from ..errors import InputError

#: one frame's overlay text: lines, or one string split on newlines, or None (no text)
OverlayEntry = Sequence[str] | str | None


@dataclass(frozen=True, eq=False)
class Frames:
    """The joints of every video frame.

    Attributes:
        times: (F,) frame times (s), non-decreasing. Used for validation only: the video plays
            frame ``i`` at ``i / fps`` (``VideoSettings.fps``), so resample to ``1 / fps``
            spacing beforehand for real-time playback (``render_pass`` warns otherwise).
        qpos: (F, nq) joint positions per frame (rad / m, MuJoCo's qpos layout).
    """

    times: np.ndarray
    qpos: np.ndarray

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float)
        qpos = np.asarray(self.qpos, dtype=float)
        if times.ndim != 1 or times.size == 0:
            raise InputError(f"times must be a non-empty (F,) array, got shape {times.shape}")
        if qpos.ndim != 2 or len(qpos) != times.size:
            raise InputError(f"qpos must have shape (F, nq) with F = {times.size} rows, "
                             f"got {qpos.shape}")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(qpos))):
            raise InputError("times and qpos must be finite")
        if np.any(np.diff(times) < 0):
            raise InputError("times must be non-decreasing")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "qpos", qpos)

    def __len__(self) -> int:
        """F, the number of frames."""
        return self.times.size

    def checked(self, model: mujoco.MjModel) -> Frames:
        """These frames if their qpos rows fit ``model`` (nq columns); InputError otherwise."""
        if self.qpos.shape != (len(self), model.nq):
            raise InputError(f"qpos must have shape (F, nq) = ({len(self)}, {model.nq}), "
                             f"got {self.qpos.shape}")
        return self

    def median_spacing(self) -> float:
        """The median time between frames (s); 0 for a single frame."""
        return float(np.median(np.diff(self.times))) if len(self) > 1 else 0.0


@dataclass(frozen=True, eq=False)
class BeadPath:
    """The weld bead as a polyline laid over the frames.

    Attributes:
        points: (K, 3) seam points in the ``site`` frame (m), in weld order.
        normals: (K, 3) unit outward surface normals at ``points`` (same frame): the bead sits
            on the surface and its crest shows out of a groove. ``None``: the crest is taken
            toward the camera.
        count: (F,) how many of ``points`` are laid at each frame, in [0, K]; a fractional
            part extends the bead partway to the next point. ``None``: all K laid in every
            frame.
        site: name of the model site whose frame the points are in (e.g. the workpiece frame;
            the part may move with a positioner).
        rgba: the bead's colour, or None for the settings' (several beads, e.g. the layers
            of a multi-pass weld, each in its own colour).
    """

    points: np.ndarray
    normals: np.ndarray | None = None
    count: np.ndarray | None = None
    site: str = "work_frame"
    #: this bead's colour (RGBA in [0, 1]); None: ``VideoSettings.bead_rgba``
    rgba: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.points is None:
            if self.count is not None or self.normals is not None:
                raise InputError("bead_count or bead_normals given without bead_points")
            raise InputError("bead_points must be a finite (K, 3) array, got None "
                             "(pass bead=None to draw no bead)")
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
            raise InputError(f"bead_points must be a finite (K, 3) array, got shape {pts.shape}")
        object.__setattr__(self, "points", pts)
        if self.count is not None:
            counts = np.asarray(self.count, dtype=float)
            if counts.ndim != 1 or not np.all(np.isfinite(counts)):
                raise InputError(f"bead_count must be a finite (F,) array, "
                                 f"got shape {counts.shape}")
            if np.any(counts < 0) or np.any(counts > len(pts)):
                raise InputError(f"bead_count must lie in [0, {len(pts)}]")
            object.__setattr__(self, "count", counts)
        if self.normals is not None:
            nrm = np.asarray(self.normals, dtype=float)
            if nrm.shape != pts.shape or not np.all(np.isfinite(nrm)) or \
                    np.any(np.abs(np.linalg.norm(nrm, axis=1) - 1.0) > 1e-6):
                raise InputError(f"bead_normals must be finite unit vectors of the shape of "
                                 f"bead_points {pts.shape}, got shape {nrm.shape}")
            object.__setattr__(self, "normals", nrm)

    def checked(self, nframes: int) -> BeadPath:
        """This path if its laid counts cover ``nframes`` frames; InputError otherwise."""
        if self.count is not None and self.count.shape != (nframes,):
            raise InputError(f"bead_count must be a finite ({nframes},) array, "
                             f"got shape {self.count.shape}")
        return self

    def counts(self, nframes: int) -> np.ndarray:
        """(F,) points laid per frame: ``count``, or all K in each of ``nframes`` frames."""
        if self.count is None:
            return np.full(nframes, float(len(self.points)))
        return self.count


def _lines(entry: OverlayEntry) -> tuple[str, ...]:
    """One frame's text as lines: a string split on newlines, each item of a sequence split
    likewise (an empty item stays an empty line), ``None`` no lines."""
    if entry is None:
        return ()
    if isinstance(entry, str):
        return tuple(entry.splitlines())
    out: list[str] = []
    for line in entry:
        out.extend(str(line).splitlines() or [""])
    return tuple(out)


@dataclass(frozen=True, eq=False)
class Overlay:
    """Status text drawn at the top left of each frame.

    Attributes:
        lines: per-frame text, ``lines[i]`` the lines of frame ``i`` (a single string is split
            on newlines; ``None`` no text in that frame). ``None``: no text at all.
        ok: per-frame status: text and stripe green when True, red when False. ``None``:
            neutral text, no status.
        labels: (text, body name) pairs: each text drawn on the frame where the body's origin
            appears (e.g. "R1" on a robot's shoulder), following it; ``None`` or empty: none.
        badge: per-frame text of a highlighted badge at the top right (e.g. "ARC ON"), or
            None in frames without it. ``None``: no badge.
    Both are kept normalised: ``lines`` a tuple of line tuples, ``ok`` a tuple of bools.
    """

    lines: Sequence[OverlayEntry] | None = None
    ok: Sequence[bool] | None = None
    labels: Sequence[tuple[str, str]] | None = None
    badge: Sequence[str | None] | None = None

    def __post_init__(self) -> None:
        if self.lines is not None:
            object.__setattr__(self, "lines", tuple(_lines(e) for e in self.lines))
        if self.ok is not None:
            object.__setattr__(self, "ok", tuple(bool(x) for x in self.ok))
        object.__setattr__(self, "labels", tuple((str(a), str(b)) for a, b in
                                                 (self.labels or ())))
        if self.badge is not None:
            object.__setattr__(self, "badge", tuple(None if b is None else str(b)
                                                    for b in self.badge))

    def checked(self, nframes: int) -> Overlay:
        """This overlay if it has an entry for each of ``nframes`` frames; InputError otherwise."""
        if self.lines is not None and len(self.lines) != nframes:
            raise InputError(f"overlay has {len(self.lines)} entries for {nframes} frames")
        if self.ok is not None and len(self.ok) != nframes:
            raise InputError(f"overlay_ok has {len(self.ok)} entries for {nframes} frames")
        if self.badge is not None and len(self.badge) != nframes:
            raise InputError(f"overlay badge has {len(self.badge)} entries for {nframes} frames")
        return self

    def label_bodies(self, model: mujoco.MjModel) -> list[tuple[str, int]]:
        """The labels as (text, body id) in ``model``; InputError naming an unknown body."""
        out = []
        for text, body in self.labels:
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
            if bid < 0:
                raise InputError(f"overlay label {text!r}: body {body!r} is not in the model")
            out.append((text, bid))
        return out

    def badge_of(self, i: int) -> str | None:
        """The badge text of frame ``i`` (None: no badge)."""
        return None if self.badge is None else self.badge[i]

    def frame(self, i: int) -> tuple[tuple[str, ...], bool | None]:
        """The text lines and status of frame ``i``."""
        return (() if self.lines is None else self.lines[i],
                None if self.ok is None else self.ok[i])
