"""Bounded cost: estimate a scene's work before doing it and refuse what exceeds its budget.

Every estimate is a rough upper figure (seconds of wall time and bytes of peak memory on the
machine the constants were measured on, 2 shared cores) of one expensive step, named by the
scene key that drives it:

- the pass: plan samples x joints (duration / ``[motion] dt_s``) and simulation steps
  (duration / ``[sim] timestep_s``), the duration being the seam length / ``[weld] speed_mm_s``
  plus the ramps and the transitions, roughly;
- a mesh part: faces (counted from the file's header or lines, without loading it) for loading,
  repairing, splitting, the convex hull (qhull) and the convex decomposition (V-HACD);
- a scan CSV: rows (counted as lines) for reading and the spline through them; a smoothing spline
  (``smoothing_mm > 0``) builds a dense rows x coefficients design matrix.

``check(estimates, budget, where)`` raises :class:`~dualweld_sim.errors.InputError` (exit 2) when
their sum exceeds ``[limits] budget_s`` / ``budget_gb``, naming the key of the largest one. The
constants below were measured on this machine with the commands given beside them.
"""
from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from .errors import InputError

#: defaults of ``[limits] budget_s`` (s) and ``budget_gb`` (GB = 1e9 bytes)
DEFAULT_BUDGET_S = 600.0
DEFAULT_BUDGET_GB = 4.0

# --- the pass. Measured from `dualweld run` of zhang2012_seam2 at speed_mm_s = 1.6 (10x the
# bundled pass), with 6 agents sharing the 2 cores:
#   /usr/bin/time -f "%e s %M KB" python -m dualweld_sim.cli run S --out O --no-video --no-plots
# -> "planned 420.4 s of motion (42043 samples) in 40.40 s", "simulated 420.4 s in 42.78 s
# (210210 steps of 2.0 ms)", 117 s and 499 MB in all (the bundled pass: 6075 samples in 1.25 s,
# 30370 steps in 1.31 s, ~7 s and ~250 MB).
#: plan, analysis and output seconds per sample and joint (IK, clearance probe, checks, CSV)
PLAN_S_PER_SAMPLE_JOINT = 1.2e-4
#: plan and analysis bytes per sample and joint (joint tables, frames, checks, CSV rows)
PLAN_B_PER_SAMPLE_JOINT = 300.0
#: simulation seconds per MuJoCo step (zhang2012 cell, two arms and a part)
SIM_S_PER_STEP = 2.0e-4
#: simulation bytes per step kept (joint states, tool frames per step)
SIM_B_PER_STEP = 500.0
#: the interpreter, numpy, scipy, MuJoCo and trimesh loaded (bytes)
BASE_BYTES = 3.0e8

# --- meshes. Measured with trimesh on subdivided tee_main.stl (65k faces: load 0.9 s, hull
# 0.7 s, split 0.4 s), icosphere(6) (82k faces, 1.1 s + 3.1 s), a 262k-face tee (resource
# ru_maxrss) and V-HACD of the bracket at resolution 1e5 (1.8-2.9 s from 156 to 10k faces).
#: load + merge + fix normals + split + hull, seconds per face
MESH_S_PER_FACE = 6.0e-5
#: peak bytes per face while loading and processing
MESH_B_PER_FACE = 1.5e3
#: V-HACD of one closed concave component at resolution 1e5 (s), plus per face
VHACD_S = 6.0
VHACD_S_PER_FACE = 2.0e-5

# --- scans. Measured with scripts in the report (fit_smoothing_curve on N noisy loop points,
# 600 coefficients: N = 2000 5.8 s 67 MB, 10000 10.1 s 232 MB, 40000 27.8 s 812 MB; splprep
# s = 0 on 1e5 points 0.74 s 17 MB):
#: smoothing spline: fixed seconds (eigen-decomposition) and seconds per row at 600 coefficients
SMOOTH_S = 6.0
SMOOTH_S_PER_ROW = 6.0e-4
#: smoothing spline bytes per row at 600 coefficients (dense design matrix and its copies)
SMOOTH_B_PER_ROW = 2.0e4
#: reading a CSV row and interpolating through it (s, bytes)
ROW_S = 2.0e-5
ROW_B = 1.0e3


@dataclass(frozen=True)
class Estimate:
    """The estimated cost of one step: wall time (s), peak memory (bytes), what it is ("the
    pass", "mesh tee.stl (80000 faces)") and the scene key that drives it
    ("[weld] speed_mm_s = 0.1"); ``hint`` says how to make it cheaper."""

    seconds: float
    bytes: float
    what: str
    key: str
    hint: str = ""


@dataclass(frozen=True)
class Budget:
    """``[limits] budget_s`` (s) and ``budget_gb`` (as bytes)."""

    seconds: float = DEFAULT_BUDGET_S
    bytes: float = DEFAULT_BUDGET_GB * 1e9


def check(estimates: Iterable[Estimate], budget: Budget,
          where: str | Path | Callable[[Estimate], str] = "") -> None:
    """Refuse (InputError, exit 2) when the estimates' sum exceeds the budget, naming the
    key of the largest one (relative to the budget) and the figures; ``where`` (or
    ``where(estimate)``) prefixes the message (the scene file and the key's line)."""
    est = [e for e in estimates if e is not None]
    if not est:
        return
    total_s = sum(e.seconds for e in est)
    total_b = sum(e.bytes for e in est) + BASE_BYTES
    if total_s <= budget.seconds and total_b <= budget.bytes:
        return
    worst = max(est, key=lambda e: max(e.seconds / budget.seconds, e.bytes / budget.bytes))
    at = where(worst) if callable(where) else where
    prefix = f"{at}: " if at else ""
    rest = "" if len(est) == 1 else " with the rest of the scene"
    hint = f" or {worst.hint}" if worst.hint else ""
    raise InputError(f"{prefix}{worst.key}: {worst.what} would take about "
                     f"{fmt_seconds(worst.seconds)} and {fmt_bytes(worst.bytes)}{rest}, "
                     f"{fmt_seconds(total_s)} and {fmt_bytes(total_b)} in all (budget "
                     f"{fmt_seconds(budget.seconds)}, {fmt_bytes(budget.bytes)}); raise "
                     f"[limits] budget_s / budget_gb{hint}")


def fmt_seconds(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


def fmt_bytes(b: float) -> str:
    if b < 1e9:
        return f"{b / 1e6:.0f} MB"
    return f"{b / 1e9:.1f} GB"


# ----------------------------------------------------------------------------- estimates
def pass_estimate(duration_s: float, dt: float, timestep: float, n_joints: int, key: str,
                  hint: str = "weld faster") -> Estimate:
    """Planning ``duration_s`` of motion at plan step ``dt`` for ``n_joints`` joints and
    simulating it at MuJoCo step ``timestep`` (s)."""
    samples = duration_s / dt
    steps = duration_s / timestep
    return Estimate(seconds=samples * n_joints * PLAN_S_PER_SAMPLE_JOINT + steps * SIM_S_PER_STEP,
                    bytes=samples * n_joints * PLAN_B_PER_SAMPLE_JOINT + steps * SIM_B_PER_STEP,
                    what=f"the pass ({duration_s:.0f} s of motion: {samples:.3g} plan samples x "
                         f"{n_joints} joints, {steps:.3g} simulation steps)",
                    key=key, hint=hint)


def mesh_estimate(path: Path, key: str, *, decompose: bool = True) -> Estimate:
    """Loading, repairing and hulling the mesh file ``path`` (and a V-HACD decomposition)."""
    faces = count_faces(path)
    s = faces * MESH_S_PER_FACE + ((VHACD_S + faces * VHACD_S_PER_FACE) if decompose else 0.0)
    return Estimate(seconds=s, bytes=faces * MESH_B_PER_FACE,
                    what=f"mesh {Path(path).name} ({faces} faces)", key=key,
                    hint="simplify the mesh (fewer faces)")


def scan_estimate(path: Path, smoothing: bool, normal_smoothing: bool, key: str) -> Estimate:
    """Reading the scan CSV ``path`` and fitting its spline(s): rows counted as lines."""
    rows = count_lines(path)
    s, b = rows * ROW_S, rows * ROW_B
    fits = int(smoothing) + int(normal_smoothing)
    if fits and rows >= 8:
        n = max(8, min(rows // 2, 600)) / 600.0
        s += fits * (SMOOTH_S * n ** 2 + rows * SMOOTH_S_PER_ROW * n * n)
        b += rows * SMOOTH_B_PER_ROW * n
    return Estimate(seconds=s, bytes=b,
                    what=f"scan {Path(path).name} ({rows} rows"
                         f"{', smoothed' if fits else ''})", key=key,
                    hint="thin the scan (fewer rows)")


# ----------------------------------------------------------------------------- counting
_PLY_FACES = re.compile(rb"^element\s+face\s+(\d+)", re.MULTILINE)


def count_lines(path: Path) -> int:
    """Lines in the file (cheap: read in blocks, nothing parsed); 0 if it cannot be read."""
    n, last = 0, b"\n"
    try:
        with open(path, "rb") as f:
            while block := f.read(1 << 22):
                n += block.count(b"\n")
                last = block[-1:]
    except OSError:
        return 0
    return n + (last != b"\n")


def count_faces(path: Path) -> int:
    """Triangles a mesh file declares, without loading it: binary STL's count (bounded by the
    file size), ASCII STL's ``facet`` lines, OBJ's ``f`` lines (a polygon of k vertices counts
    k - 2), PLY's ``element face`` (a guess of 2 per vertex when absent). 0 if unreadable."""
    path = Path(path)
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(1024)
            suffix = path.suffix.lower()
            if suffix == ".stl":
                if head.lstrip().startswith(b"solid") and b"facet" in head[:1024]:
                    f.seek(0)
                    return _count_tokens(f, b"facet")
                if size >= 84:
                    declared = int.from_bytes(head[80:84], "little")
                    return int(min(declared, (size - 84) // 50))
                return 0
            if suffix == ".obj":
                f.seek(0)
                n = 0
                for line in f:
                    if line.startswith(b"f ") or line.startswith(b"f\t"):
                        n += max(1, len(line.split()) - 3)
                return n
            if suffix == ".ply":
                m = _PLY_FACES.search(head)
                if m:
                    return int(min(int(m.group(1)), size))
                return 0
    except OSError:
        return 0
    return 0


def _count_tokens(f, token: bytes) -> int:
    n = 0
    tail = b""
    while block := f.read(1 << 22):
        data = tail + block
        n += data.count(token)
        tail = data[-(len(token) - 1):]
        n -= tail.count(token)   # never: a token is longer than the tail kept
    return n


def weld_duration(task) -> tuple[float, str, float, int]:
    """(the pass's duration in s, roughly, the key driving it, its value, joints) of a resolved
    task of either cell kind: the weld length / speed, the ramps and the transitions."""
    home = getattr(task, "home", None)
    n_joints = 12 if hasattr(task, "weld") else (len(home) if home is not None else 7)
    transitions = 10.0
    if hasattr(task, "weld"):                                    # zhang2012
        w = task.weld
        if getattr(task, "seam", None) is not None:
            length = float(task.seam.length)
        elif getattr(task, "pipe", None) is not None:
            r = task.pipe.diameter / 2
            b = r / max(math.cos(task.seam_alpha), 1e-3)
            length = math.pi * (r + b) * len(w.arcs) / 2
        else:
            length = 1.0
        arcs = max(len(w.arcs), 1)
        # [[passes]]: the seam once per pass, each at its own speed (else [weld]'s)
        speeds = [p.schedule.seam.speed or w.speed for p in getattr(task, "passes", ())] \
            or [w.speed]
        return (sum(length / v + arcs * (2 * w.ramp + transitions) for v in speeds),
                "[weld] speed_mm_s", min(speeds) * 1e3, n_joints)
    seam = getattr(task, "seam", None)                          # my2019_positioner
    ramp = float(getattr(task, "ramp", 0.0))
    if seam is None:
        return task.helix.duration + 2 * ramp + transitions, "[seam] feed_mm_s", \
            task.helix.feed * 1e3, n_joints
    if seam.kind == "saddle":
        length = 2 * math.pi * seam.branch_radius * 1.2
    else:
        ext = [min(m.extents) for m in getattr(task.parts, "meshes", ())] or [0.3]
        length = math.pi * min(ext)
    return length / seam.speed + 2 * ramp + transitions, "[weld] speed_mm_s", seam.speed * 1e3, \
        n_joints
