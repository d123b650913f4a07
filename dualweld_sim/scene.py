"""Scene files (TOML): loading and validation into typed, SI-unit dataclasses.

Scene content is data: nothing in it is evaluated. Every problem raises InputError naming the
file, the key and what is wrong (with the nearest valid key for a misspelt one). Degrees and
millimetres appear only in key names ending ``_deg`` and ``_mm`` and are converted here.
"""
from __future__ import annotations

import dataclasses
import difflib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import transforms as tf
from .errors import InputError
from .kinematics.branches import LIMIT_TOL
from .seams.from_scene import GEOMETRY_SEAM_TYPES, MeshPartsSpec, SceneSeam, SeamSpec, \
    load_parts

DEFAULT_SCENE = Path(__file__).resolve().parent.parent / "scenes" / "zhang2012_seam2.toml"
#: cell kinds a scene may name in [scene] cell
CELLS = ("zhang2012", "my2019_positioner")
#: [workpiece] types of the zhang2012 cell and the [seam] types each takes
WORKPIECE_TYPES = ("bent_pipe", "mesh")
SEAM_TYPES = ("mitre_oval",) + GEOMETRY_SEAM_TYPES
MAX_PARTS = 16
MAX_PIECES = 12


@dataclass(frozen=True)
class PipeSpec:
    """Segmented right-angle bend (metres, radians)."""

    bend_radius: float
    diameter: float
    wall: float
    mitre_angles: tuple[float, ...]
    straight_length: float


@dataclass(frozen=True)
class WeldSpec:
    """Welding task: spot in R1 (m), travel yaw, speed (m/s), torch angles (rad), ramps (s)."""

    spot: np.ndarray
    travel_yaw: float
    speed: float
    travel_angle: float
    work_angle: float
    torch_roll: float
    ramp: float
    lift: float
    arcs: tuple[int, ...]


@dataclass(frozen=True)
class MotionSpec:
    """Sampling and transition limits (s, rad/s^2, fractions)."""

    dt: float
    max_accel: np.ndarray           # (6,) rad/s^2 per joint (both arms)
    transition_speed_fraction: float
    approach_speed: float           # m/s along the torch axis


@dataclass(frozen=True)
class LimitsSpec:
    """Check limits (SI)."""

    max_planned_seam_deviation: float
    max_seam_deviation: float
    max_downhand_deviation: float
    max_torch_angle_deviation: float
    min_clearance: float


@dataclass(frozen=True)
class OutputSpec:
    """What a run writes besides the report and the tables: the MP4 (and its frame size in
    pixels and rate in frames/s) and the plots."""

    video: bool
    width: int
    height: int
    fps: int
    plots: bool = True


@dataclass(frozen=True)
class Scene:
    """A complete two-robot welding task of the Zhang & Ouyang cell."""

    name: str
    path: Path
    description: str
    robot_model: str
    T_R1_R2: np.ndarray
    T_R1_R2_source: str
    T_E1_T1: np.ndarray
    T_E2_T2: np.ndarray
    T_T2_u: np.ndarray
    pipe: PipeSpec | None             # the bent pipe (None for a mesh workpiece)
    seam_index: int
    seam_alpha: float
    weld: WeldSpec
    motion: MotionSpec
    limits: LimitsSpec
    output: OutputSpec
    floor_z: float
    pedestal_height: float
    timestep: float
    home: dict[str, np.ndarray | None] = field(default_factory=dict)
    workpiece_type: str = "bent_pipe"
    #: a mesh workpiece ([workpiece] type = "mesh"): files, scale, part frame in u, grip, wall
    parts: MeshPartsSpec | None = None
    #: a seam from geometry ([seam] type saddle, mesh_intersection, polyline, mesh_edge): the
    #: table as read, and the seam built from it (pieces welded as weld.arcs = 1..pieces)
    seam_spec: SeamSpec | None = None
    seam: SceneSeam | None = None


# ----------------------------------------------------------------------------- schema helpers
_SCHEMA: dict[str, set[str]] = {
    "": {"scene", "robots", "tools", "workpiece", "seam", "weld", "motion", "limits", "sim",
         "output"},
    "scene": {"name", "description", "cell"},
    "robots": {"model", "calibration", "tool1_mm", "tool2_mm", "T_R1_R2_xyz_mm", "T_R1_R2_rpy_deg",
               "r1_home_deg", "r2_home_deg", "pedestal_height_mm", "floor_z_mm"},
    "tools": {"torch_xyz_mm", "torch_rpy_deg", "gripper_xyz_mm", "gripper_rpy_deg"},
    "workpiece": {"type", "bend_radius_mm", "diameter_mm", "wall_mm", "mitre_angles_deg",
                  "straight_length_mm", "T2_in_u_xyz_mm", "T2_in_u_rpy_deg", "parts", "scale",
                  "part_xyz_mm", "part_rpy_deg", "grip_diameter_mm"},
    "seam": {"type", "mitre", "alpha_deg", "arcs", "pieces", "start_near_mm", "reverse",
             "main_radius_mm", "branch_radius_mm", "branch_offset_mm", "branch_angle_deg",
             "parts", "near_mm", "csv", "smoothing_mm", "normal_smoothing_deg", "closed", "part",
             "sharp_angle_deg", "corner_angle_deg", "loop"},
    "weld": {"spot_mm", "travel_yaw_deg", "speed_mm_s", "travel_angle_deg", "work_angle_deg",
             "torch_roll_deg", "ramp_s", "lift_mm"},
    "motion": {"dt_s", "max_accel_deg_s2", "transition_speed_fraction", "approach_speed_mm_s"},
    "limits": {"max_planned_seam_deviation_mm", "max_seam_deviation_mm",
               "max_downhand_deviation_deg", "max_torch_angle_deviation_deg",
               "min_clearance_mm"},
    "sim": {"timestep_s"},
    "output": {"video", "width", "height", "fps", "plots"},
}


#: bounds of what a scene may give; anything outside is refused as a units or typing slip
MAX_POSITION_MM = 100_000.0              # positions in a cell: within 100 m
MAX_TOOL_MM = 10_000.0                   # tool and grip offsets: within 10 m
MAX_ANGLE_DEG = 360.0                    # roll-pitch-yaw, yaw and roll angles
MIN_SIZE_MM, MAX_SIZE_MM = 1.0, 10_000.0  # workpiece dimensions
MAX_SCENE_BYTES = 1_000_000              # a scene file is a few kB
MAX_NAME_CHARS = 200
#: keys of [workpiece] and [seam] by type (the rest of _SCHEMA's keys belong to other types)
_WORKPIECE_KEYS = {
    "bent_pipe": {"type", "bend_radius_mm", "diameter_mm", "wall_mm", "mitre_angles_deg",
                  "straight_length_mm", "T2_in_u_xyz_mm", "T2_in_u_rpy_deg"},
    "mesh": {"type", "parts", "scale", "part_xyz_mm", "part_rpy_deg", "grip_diameter_mm",
             "wall_mm", "T2_in_u_xyz_mm", "T2_in_u_rpy_deg"},
}
_PIECE_KEYS = {"type", "pieces", "start_near_mm", "reverse"}
_SEAM_KEYS = {
    "mitre_oval": {"type", "mitre", "alpha_deg", "arcs"},
    "saddle": _PIECE_KEYS | {"main_radius_mm", "branch_radius_mm", "branch_offset_mm",
                             "branch_angle_deg"},
    "mesh_intersection": _PIECE_KEYS | {"parts", "near_mm", "smoothing_mm",
                                        "normal_smoothing_deg"},
    "polyline": _PIECE_KEYS | {"csv", "smoothing_mm", "normal_smoothing_deg", "closed"},
    "mesh_edge": _PIECE_KEYS | {"part", "sharp_angle_deg", "corner_angle_deg", "loop",
                                "near_mm", "smoothing_mm", "normal_smoothing_deg"},
}
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_HEADER = re.compile(r"^\[\[?\s*([^\[\]]*?)\s*\]\]?\s*(#.*)?$")


def _toml(v: Any, depth: int = 0) -> str:
    """A value as TOML would spell it (true, "text", [1, 2], {a = 1}), nested at most 8 deep."""
    if depth > 8:
        return "..."
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x, depth + 1) for x in v[:8]) + (", ...]" if len(v) > 8
                                                                       else "]")
    if isinstance(v, dict):
        items = [f"{k if _BARE_KEY.fullmatch(k) else json.dumps(k)} = {_toml(x, depth + 1)}"
                 for k, x in list(v.items())[:8]]
        return "{" + ", ".join(items) + (", ...}" if len(v) > 8 else "}")
    if hasattr(v, "isoformat"):
        return v.isoformat()
    return repr(v)


def _show(v: Any, limit: int = 60) -> str:
    """A value as TOML spells it, cut to ``limit`` characters (messages stay one short line)."""
    s = _toml(v)
    return s if len(s) <= limit else s[:limit - 3] + "..."


def _as_float(v: Any) -> float | None:
    """v as a finite float if it is a TOML number (not a bool), else None."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    try:
        f = float(v)
    except OverflowError:   # TOML integers are unbounded in tomllib
        return None
    return f if math.isfinite(f) else None


def _range_text(lo: float | None, hi: float | None) -> str:
    if lo is not None and hi is not None:
        return f"outside [{lo:g}, {hi:g}]"
    return f"below {lo:g}" if lo is not None else f"above {hi:g}"


class _Reader:
    """Typed access to a parsed scene; every refusal is an InputError naming file, line, key.

    ``text`` (the file's text) lets messages carry the line of the key; without it they name
    the file and the table only.
    """

    def __init__(self, path: Path, data: dict[str, Any], text: str | None = None):
        self.path = path
        self.data = data
        self.text = text

    # -- locating keys in the text (best effort: plain and quoted keys, [table] headers)
    def line_of(self, table: str, key: str | None = None) -> int | None:
        """Line of ``key`` in ``[table]`` (of the table header if key is None or not found)."""
        if self.text is None:
            return None
        current, header_line = "", None
        key_re = None if key is None else re.compile(
            r"""^\s*(?:"{0}"|'{0}'|{0})\s*[=.]""".format(re.escape(key)))
        for i, raw in enumerate(self.text.splitlines(), start=1):
            m = _HEADER.match(raw.strip())
            if m:
                current = m.group(1).strip().strip("\"'")
                if table == "" and key is not None and current == key:
                    return i
                if current == table and header_line is None:
                    header_line = i
                continue
            if key_re is not None and current == table and key_re.match(raw):
                return i
        return header_line

    def fail(self, where: str, msg: str, key: str | None = None) -> InputError:
        table = "" if where == "top level" else where
        line = self.line_of(table, key) if (key is not None or table) else None
        at = f"{self.path.name}:{line}" if line else self.path.name
        return InputError(f"{at}: [{where}] {msg}")

    def check_keys(self, table: str, d: dict[str, Any], valid: set[str] | None = None) -> None:
        valid = _SCHEMA[table] if valid is None else valid
        for key in d:
            if key not in valid:
                near = difflib.get_close_matches(key, sorted(valid), n=1)
                hint = f"; did you mean {_show(near[0])}?" if near else ""
                where = table or "top level"
                raise self.fail(where, f"unknown key {_show(key)}{hint} "
                                f"(valid: {', '.join(sorted(valid))})", key)

    def table(self, name: str, required: bool = True, valid: set[str] | None = None
              ) -> dict[str, Any]:
        if name not in self.data:
            if required:
                raise self.fail("top level", f"missing table [{name}]", name)
            return {}
        d = self.data[name]
        if not isinstance(d, dict):
            raise self.fail(name, f"must be a table, got {_show(d)}", None)
        self.check_keys(name, d, valid)
        return d

    def number(self, table: str, d: dict[str, Any], key: str, default: float | None = None,
               lo: float | None = None, hi: float | None = None, positive: bool = False) -> float:
        if key not in d:
            if default is None:
                raise self.fail(table, f"missing key {_show(key)}")
            return float(default)
        v = d[key]
        f = _as_float(v)
        if f is None:
            raise self.fail(table, f"{key} must be a finite number, got {_show(v)}", key)
        if positive and f <= 0:
            raise self.fail(table, f"{key} must be > 0, got {_show(v)}", key)
        if (lo is not None and f < lo) or (hi is not None and f > hi):
            raise self.fail(table, f"{key} = {_show(v)} is {_range_text(lo, hi)}", key)
        return f

    def integer(self, table: str, d: dict[str, Any], key: str, default: int | None = None,
                lo: int | None = None, hi: int | None = None) -> int:
        if key not in d:
            if default is None:
                raise self.fail(table, f"missing key {_show(key)}")
            return int(default)
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(table, f"{key} must be an integer, got {_show(v)}", key)
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise self.fail(table, f"{key} = {_show(v)} is {_range_text(lo, hi)}", key)
        return v

    def vector(self, table: str, d: dict[str, Any], key: str, n: int,
               default: list[float] | None = None, lo: float | None = None,
               hi: float | None = None) -> np.ndarray:
        if key not in d:
            if default is None:
                raise self.fail(table, f"missing key {_show(key)}")
            return np.asarray(default, dtype=float)
        v = d[key]
        vals = [_as_float(x) for x in v] if isinstance(v, list) else []
        if not isinstance(v, list) or len(v) != n or any(x is None for x in vals):
            raise self.fail(table, f"{key} must be a list of {n} finite numbers, got {_show(v)}",
                            key)
        for i, x in enumerate(vals):
            if (lo is not None and x < lo) or (hi is not None and x > hi):
                raise self.fail(table, f"{key}[{i}] = {_show(v[i])} is {_range_text(lo, hi)}",
                                key)
        return np.asarray(vals, dtype=float)

    def string(self, table: str, d: dict[str, Any], key: str, default: str | None = None) -> str:
        if key not in d:
            if default is None:
                raise self.fail(table, f"missing key {_show(key)}")
            return default
        v = d[key]
        if not isinstance(v, str):
            raise self.fail(table, f"{key} must be a string, got {_show(v)}", key)
        return v

    def boolean(self, table: str, d: dict[str, Any], key: str, default: bool) -> bool:
        v = d.get(key, default)
        if not isinstance(v, bool):
            raise self.fail(table, f"{key} must be true or false, got {_show(v)}", key)
        return v

    def choice(self, table: str, d: dict[str, Any], key: str, default: str | None,
               choices: list[str] | tuple[str, ...], what: str) -> str:
        """A string that must be one of ``choices`` (the message lists them, nearest first)."""
        v = self.string(table, d, key, default)
        if v not in choices:
            near = difflib.get_close_matches(v, list(choices), n=1)
            hint = f"; did you mean {_show(near[0])}?" if near else ""
            raise self.fail(table, f"unknown {what} {_show(v)}{hint} (available: "
                            f"{', '.join(choices)})", key)
        return v

    def text_line(self, table: str, d: dict[str, Any], key: str, default: str) -> str:
        """A short one-line string (names): no control characters, at most MAX_NAME_CHARS."""
        v = self.string(table, d, key, default)
        if not v.strip() or len(v) > MAX_NAME_CHARS or any(ord(c) < 32 or ord(c) == 127
                                                            for c in v):
            raise self.fail(table, f"{key} must be a non-empty line of at most {MAX_NAME_CHARS} "
                            f"characters without control characters, got {_show(v)}", key)
        return v

    def file(self, table: str, d: dict[str, Any], key: str) -> Path:
        """An existing file named relative to the scene file's folder."""
        v = self.string(table, d, key)
        if not v or "\x00" in v:
            raise self.fail(table, f"{key} must name a file, got {_show(v)}", key)
        f = self.path.parent / v
        try:
            is_dir, ok = f.is_dir(), f.is_file()
        except OSError:
            is_dir = ok = False
        if is_dir:
            raise self.fail(table, f"{key} {_show(v)} is a directory, expected a file", key)
        if not ok:
            raise self.fail(table, f"{key} file {_show(v)} not found (relative to the scene file's "
                            f"folder {self.path.parent.resolve()})", key)
        return f.resolve()


def _pose_mm_deg(xyz_mm: np.ndarray, rpy_deg: np.ndarray) -> np.ndarray:
    return tf.from_xyz_rpy(xyz_mm * 1e-3, np.deg2rad(rpy_deg))


def _read_scene_text(p: Path) -> str:
    """The scene file's text; InputError for a missing, unreadable, oversized or binary file."""
    try:
        if not p.exists():
            raise InputError(f"scene file not found: {p}")
        if p.is_dir():
            raise InputError(f"scene file {p} is a directory, expected a TOML file")
        if not p.is_file():
            raise InputError(f"scene file {p} is not a regular file (a device or pipe?)")
        if p.stat().st_size > MAX_SCENE_BYTES:
            raise InputError(f"scene file {p} is {p.stat().st_size} bytes; a scene is at most "
                             f"{MAX_SCENE_BYTES} bytes")
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{p.name}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
        why = getattr(exc, "strerror", None) or str(exc)
        raise InputError(f"scene file {p}: cannot read ({why})") from None


def _parse_toml(p: Path, text: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            n = int(m.group(1))
            lines = text.splitlines()
            src = lines[n - 1].strip() if 0 < n <= len(lines) else ""
            msg = msg[:m.start()].strip()
            raise InputError(f"{p.name}:{n}: broken TOML: {msg} at line {n}, column "
                             f"{m.group(2)}" + (f": {_show(src, 80)}" if src else "")) from None
        raise InputError(f"{p.name}: broken TOML: {msg}") from None
    except RecursionError:
        raise InputError(f"{p.name}: broken TOML: arrays or tables nested too deeply") from None
    except ValueError as exc:  # an integer beyond Python's int-from-text limit (4300 digits)
        m = re.search(r"\d{1000,}", text)
        n = text.count("\n", 0, m.start()) + 1 if m else None
        at = f"{p.name}:{n}" if n else p.name
        raise InputError(f"{at}: broken TOML: number too long ({_show(str(exc), 70)})") from None


def load(path: str | Path | None = None) -> Scene:
    """Load and validate a scene file (default: the bundled seam-2 scene)."""
    p = Path(path) if path is not None else DEFAULT_SCENE
    text = _read_scene_text(p)
    data = _parse_toml(p, text)
    r = _Reader(p, data, text)
    if not isinstance(data.get("scene", {}), dict):
        raise r.fail("scene", "must be a table")
    sc = r.table("scene", required=False)
    name = r.string("scene", sc, "name", p.stem)
    cell = r.string("scene", sc, "cell", "zhang2012")
    if cell == "my2019_positioner":
        from .scene_positioner import load_positioner_scene

        return load_positioner_scene(r, p)
    if cell != "zhang2012":
        raise r.fail("scene", f"unknown cell {cell!r}; available cells: "
                     f"{', '.join(CELLS)}", "cell")
    r.check_keys("", data)
    name = r.text_line("scene", sc, "name", p.stem)
    return _load_zhang(r, p, name, sc)


def _load_zhang(r: _Reader, p: Path, name: str, sc: dict[str, Any]) -> Scene:
    """The rest of a scene of the Zhang & Ouyang two-robot cell."""
    from . import robots as robot_registry

    pos, tool, ang = ((-MAX_POSITION_MM, MAX_POSITION_MM), (-MAX_TOOL_MM, MAX_TOOL_MM),
                      (-MAX_ANGLE_DEG, MAX_ANGLE_DEG))
    rb = r.table("robots")
    model = r.choice("robots", rb, "model", "zhang2012_arm", robot_registry.names(),
                     "robot model")
    arm = robot_registry.get(model)
    if "calibration" in rb and ("T_R1_R2_xyz_mm" in rb or "T_R1_R2_rpy_deg" in rb):
        raise r.fail("robots", "give either calibration or T_R1_R2_xyz_mm/_rpy_deg, not both",
                     "calibration")
    if "calibration" in rb:
        csv = r.file("robots", rb, "calibration")
        from .calibration import calibrate_joints, load_touch_points

        tool1 = r.vector("robots", rb, "tool1_mm", 3, [0.0, 0.0, 303.0], *tool) * 1e-3
        tool2 = r.vector("robots", rb, "tool2_mm", 3, [0.0, 0.0, 210.0], *tool) * 1e-3
        try:
            tp = load_touch_points(csv)
            cal, _, _ = calibrate_joints(tp.q_r1, tp.q_r2, tool1, tool2, arm, arm, tp.names)
        except InputError as exc:
            msg = str(exc).removeprefix(f"{csv}: ")
            raise r.fail("robots", f"calibration {csv.name}: {msg}", "calibration") from None
        T12, src = cal.T_R1_R2, f"calibrated from {csv.name} ({cal.method})"
    else:
        for k in ("tool1_mm", "tool2_mm"):
            if k in rb:
                raise r.fail("robots", f"{k} is the calibration tool and only applies with "
                             "calibration", k)
        if "T_R1_R2_xyz_mm" not in rb:
            raise r.fail("robots", 'missing key "T_R1_R2_xyz_mm": give Robot2\'s base in R1 '
                         "(T_R1_R2_xyz_mm, T_R1_R2_rpy_deg) or a calibration file")
        T12 = _pose_mm_deg(r.vector("robots", rb, "T_R1_R2_xyz_mm", 3, None, *pos),
                           r.vector("robots", rb, "T_R1_R2_rpy_deg", 3, [0, 0, 0], *ang))
        src = "given in the scene"
    home: dict[str, np.ndarray | None] = {}
    for k in ("r1", "r2"):
        key = f"{k}_home_deg"
        if key not in rb:
            home[k] = None
            continue
        q_deg = r.vector("robots", rb, key, arm.n)
        q = np.deg2rad(q_deg)
        lo, hi = arm.limits.lower, arm.limits.upper
        bad = np.flatnonzero((q < lo - LIMIT_TOL) | (q > hi + LIMIT_TOL))
        if len(bad):
            j = int(bad[0])
            raise r.fail("robots", f"{key}: joint {j + 1} = {q_deg[j]:g} deg is outside its "
                         f"range [{np.rad2deg(lo[j]):g}, {np.rad2deg(hi[j]):g}] deg ({model})",
                         key)
        home[k] = q

    tl = r.table("tools")
    T_E1_T1 = _pose_mm_deg(r.vector("tools", tl, "torch_xyz_mm", 3, [0, 0, 303], *tool),
                           r.vector("tools", tl, "torch_rpy_deg", 3, [0, -45, 0], *ang))
    T_E2_T2 = _pose_mm_deg(r.vector("tools", tl, "gripper_xyz_mm", 3, [0, 0, 210], *tool),
                           r.vector("tools", tl, "gripper_rpy_deg", 3, [0, 0, 0], *ang))

    wp = r.table("workpiece")
    wtype = r.choice("workpiece", wp, "type", "bent_pipe", WORKPIECE_TYPES, "workpiece type")
    _check_type_keys(r, "workpiece", wp, wtype, _WORKPIECE_KEYS)
    pipe: PipeSpec | None = None
    parts: MeshPartsSpec | None = None
    mitres = np.zeros(0)
    if wtype == "bent_pipe":
        mitres = r.vector("workpiece", wp, "mitre_angles_deg", 3, [15, 45, 75])
        if not np.all(np.diff(mitres) > 0) or mitres[0] <= 0 or mitres[-1] >= 90:
            raise r.fail("workpiece", "mitre_angles_deg must increase strictly within (0, 90), "
                         f"got {_show(wp.get('mitre_angles_deg'))}", "mitre_angles_deg")
        size = (MIN_SIZE_MM, MAX_SIZE_MM)
        pipe = PipeSpec(
            bend_radius=r.number("workpiece", wp, "bend_radius_mm", 300, *size) * 1e-3,
            diameter=r.number("workpiece", wp, "diameter_mm", 200, *size) * 1e-3,
            wall=r.number("workpiece", wp, "wall_mm", 8, 0.1, MAX_SIZE_MM) * 1e-3,
            mitre_angles=tuple(np.deg2rad(mitres)),
            straight_length=r.number("workpiece", wp, "straight_length_mm", 400, *size) * 1e-3,
        )
        d_mm, r_mm, w_mm = pipe.diameter * 1e3, pipe.bend_radius * 1e3, pipe.wall * 1e3
        if pipe.diameter / 2 >= pipe.bend_radius:
            raise r.fail("workpiece", f"diameter_mm ({d_mm:g}) must be smaller than twice "
                         f"bend_radius_mm ({r_mm:g})", "diameter_mm")
        if pipe.wall >= pipe.diameter / 2:
            raise r.fail("workpiece", f"wall_mm ({w_mm:g}) must be smaller than half of "
                         f"diameter_mm ({d_mm:g})", "wall_mm")
    else:
        parts = _mesh_workpiece(r, wp)
    T_u_T2 = _pose_mm_deg(r.vector("workpiece", wp, "T2_in_u_xyz_mm", 3, None, *pos),
                          r.vector("workpiece", wp, "T2_in_u_rpy_deg", 3, [0, 0, 0], *ang))
    if parts is not None and parts.grip_diameter is None:
        from .sim.zhang_cell import grip_section

        try:
            grip_section(list(parts.meshes), T_u_T2)
        except InputError as exc:
            raise r.fail("workpiece", f"{exc} (or give grip_diameter_mm)",
                         "T2_in_u_xyz_mm") from None

    se = r.table("seam")
    stype = r.choice("seam", se, "type", "mitre_oval" if wtype == "bent_pipe" else None,
                     SEAM_TYPES, "seam type")
    if (stype == "mitre_oval") != (wtype == "bent_pipe"):
        raise r.fail("seam", f"type {_show(stype)} does not fit [workpiece] type "
                     f"{_show(wtype)}: the bent pipe takes mitre_oval, a mesh workpiece "
                     f"{', '.join(GEOMETRY_SEAM_TYPES)}", "type")
    _check_type_keys(r, "seam", se, stype, _SEAM_KEYS)
    seam_spec: SeamSpec | None = None
    seam: SceneSeam | None = None
    if stype == "mitre_oval":
        mitre = r.integer("seam", se, "mitre", 2, 1, len(mitres))
        arcs = se.get("arcs", [1, 2])
        if not isinstance(arcs, list) or not arcs or any(
                isinstance(a, bool) or not isinstance(a, int) or a not in (1, 2) for a in arcs) \
                or len(set(arcs)) != len(arcs):
            raise r.fail("seam", f"arcs must be a non-empty list of distinct arcs from [1, 2], "
                         f"got {_show(arcs)}", "arcs")
        # alpha: half the angle between the axes of the sections meeting at the mitre (15 deg
        # for the paper's four-section bend with mitres at 15, 45, 75 deg)
        alpha = np.deg2rad(r.number("seam", se, "alpha_deg", 15.0, lo=0.0, hi=45.0))
    else:
        assert parts is not None
        seam_spec, seam = _geometry_seam(r, se, stype, parts)
        mitre, alpha, arcs = 1, 0.0, list(range(1, seam_spec.pieces + 1))

    wd = r.table("weld")
    weld = WeldSpec(
        spot=r.vector("weld", wd, "spot_mm", 3, None, *pos) * 1e-3,
        travel_yaw=np.deg2rad(r.number("weld", wd, "travel_yaw_deg", 0.0, *ang)),
        speed=r.number("weld", wd, "speed_mm_s", lo=0.1, hi=500.0) * 1e-3,
        travel_angle=np.deg2rad(r.number("weld", wd, "travel_angle_deg", 0.0, lo=-45, hi=45)),
        work_angle=np.deg2rad(r.number("weld", wd, "work_angle_deg", 0.0, lo=-45, hi=45)),
        torch_roll=np.deg2rad(r.number("weld", wd, "torch_roll_deg", 0.0, *ang)),
        ramp=r.number("weld", wd, "ramp_s", 1.0, lo=0.0, hi=30.0),
        lift=r.number("weld", wd, "lift_mm", 80.0, lo=1.0, hi=1000.0) * 1e-3,
        arcs=tuple(int(a) for a in arcs),
    )

    mo = r.table("motion", required=False)
    motion = MotionSpec(
        dt=r.number("motion", mo, "dt_s", 0.01, lo=1e-4, hi=0.1),
        max_accel=np.deg2rad(r.vector("motion", mo, "max_accel_deg_s2", 6,
                                      [180, 180, 180, 220, 220, 400], lo=0.0, hi=100_000.0)),
        transition_speed_fraction=r.number("motion", mo, "transition_speed_fraction", 0.5,
                                           lo=0.01, hi=1.0),
        approach_speed=r.number("motion", mo, "approach_speed_mm_s", 50.0, lo=1.0,
                                hi=2000.0) * 1e-3,
    )
    if np.any(motion.max_accel <= 0):
        raise r.fail("motion", "max_accel_deg_s2 must be > 0 for every joint",
                     "max_accel_deg_s2")

    li = r.table("limits", required=False)
    limits = LimitsSpec(
        max_planned_seam_deviation=r.number("limits", li, "max_planned_seam_deviation_mm", 0.001,
                                            positive=True, hi=1000.0) * 1e-3,
        max_seam_deviation=r.number("limits", li, "max_seam_deviation_mm", 0.5,
                                    positive=True, hi=1000.0) * 1e-3,
        max_downhand_deviation=np.deg2rad(r.number("limits", li, "max_downhand_deviation_deg",
                                                   0.1, positive=True, hi=180.0)),
        max_torch_angle_deviation=np.deg2rad(r.number("limits", li,
                                                      "max_torch_angle_deviation_deg", 0.1,
                                                      positive=True, hi=180.0)),
        min_clearance=r.number("limits", li, "min_clearance_mm", 5.0, lo=0.0, hi=1000.0) * 1e-3,
    )
    sim = r.table("sim", required=False)
    out = r.table("output", required=False)
    output = OutputSpec(
        video=r.boolean("output", out, "video", True),
        width=r.integer("output", out, "width", 960, lo=16, hi=7680),
        height=r.integer("output", out, "height", 540, lo=16, hi=4320),
        fps=r.integer("output", out, "fps", 30, lo=1, hi=240),
        plots=r.boolean("output", out, "plots", True),
    )
    return Scene(
        name=name, path=p.resolve(), description=r.string("scene", sc, "description", ""),
        robot_model=model, T_R1_R2=T12, T_R1_R2_source=src, T_E1_T1=T_E1_T1, T_E2_T2=T_E2_T2,
        T_T2_u=tf.inv(T_u_T2), pipe=pipe, seam_index=mitre, seam_alpha=float(alpha), weld=weld,
        motion=motion, limits=limits, output=output,
        floor_z=r.number("robots", rb, "floor_z_mm", -1300.0, *pos) * 1e-3,
        pedestal_height=r.number("robots", rb, "pedestal_height_mm", 1300.0, positive=True,
                                 hi=MAX_POSITION_MM) * 1e-3,
        timestep=r.number("sim", sim, "timestep_s", 0.002, lo=1e-5, hi=0.01),
        home=home, workpiece_type=wtype, parts=parts, seam_spec=seam_spec, seam=seam,
    )


# ----------------------------------------------------------------------------- mesh workpieces
def _check_type_keys(r: _Reader, table: str, d: dict[str, Any], kind: str,
                     by_type: dict[str, set[str]]) -> None:
    """Refuse keys that belong to another type of this table (the message names the types
    that take them); misspelt keys were refused already by the table's schema."""
    valid = by_type[kind]
    for key in d:
        if key not in valid:
            owners = [t for t, keys in by_type.items() if key in keys]
            raise r.fail(table, f"{key} does not apply to type = {_show(kind)} (it belongs to "
                         f"type {' or '.join(_show(o) for o in owners)}; valid here: "
                         f"{', '.join(sorted(valid))})", key)


def _mesh_files(r: _Reader, table: str, d: dict[str, Any], key: str) -> tuple[Path, ...]:
    """A non-empty list of mesh files (STL, OBJ, PLY) named relative to the scene's folder."""
    from .sim.mesh_workpiece import SUPPORTED_SUFFIXES

    v = d.get(key)
    if v is None:
        raise r.fail(table, f"missing key {_show(key)}: the part mesh files, e.g. parts = "
                     '["part.stl"] (relative to the scene file)')
    if not isinstance(v, list) or not v or len(v) > MAX_PARTS or \
            any(not isinstance(x, str) for x in v):
        raise r.fail(table, f"{key} must be a list of 1 to {MAX_PARTS} file names, got "
                     f"{_show(v)}", key)
    out = []
    for i, name in enumerate(v):
        f = r.file(table, {key: name}, key)
        if f.suffix.lower() not in SUPPORTED_SUFFIXES:
            raise r.fail(table, f"{key}[{i}] {_show(name)}: unsupported mesh format (use "
                         f"{', '.join(SUPPORTED_SUFFIXES)})", key)
        out.append(f)
    if len(set(out)) != len(out):
        raise r.fail(table, f"{key} names the same file twice: {_show(v)}", key)
    return tuple(out)


def _mesh_workpiece(r: _Reader, wp: dict[str, Any]) -> MeshPartsSpec:
    pos, ang = (-MAX_POSITION_MM, MAX_POSITION_MM), (-MAX_ANGLE_DEG, MAX_ANGLE_DEG)
    files = _mesh_files(r, "workpiece", wp, "parts")
    scale = r.number("workpiece", wp, "scale", 1.0, positive=True, hi=1000.0)
    T = _pose_mm_deg(r.vector("workpiece", wp, "part_xyz_mm", 3, [0, 0, 0], *pos),
                     r.vector("workpiece", wp, "part_rpy_deg", 3, [0, 0, 0], *ang))
    grip = None
    if "grip_diameter_mm" in wp:
        grip = r.number("workpiece", wp, "grip_diameter_mm", None, MIN_SIZE_MM,
                        MAX_SIZE_MM) * 1e-3
    wall = None
    if "wall_mm" in wp:
        wall = r.number("workpiece", wp, "wall_mm", None, 0.1, MAX_SIZE_MM) * 1e-3
    spec = MeshPartsSpec(parts=files, scale=scale, T_u_part=T, grip_diameter=grip, wall=wall)
    try:
        meshes = tuple(load_parts(spec))
    except InputError as exc:
        raise r.fail("workpiece", f"parts: {exc}", "parts") from None
    for f, m in zip(files, meshes):
        if wall is None and not (m.is_watertight and m.volume > 0):
            raise r.fail("workpiece", f"parts: {f.name} is not a closed (watertight) solid, so "
                         "it has no solid mass: give wall_mm (a sheet of that thickness)", "parts")
    return dataclasses.replace(spec, meshes=meshes)


def _part_index(r: _Reader, se: dict[str, Any], key: str, default: int, n: int) -> int:
    return r.integer("seam", se, key, default, 0, n - 1)


def _geometry_seam(r: _Reader, se: dict[str, Any], kind: str, parts: MeshPartsSpec
                   ) -> tuple[SeamSpec, SceneSeam]:
    """Read a geometry seam's keys (SI) and build it (seams/from_scene.py); geometry that gives
    no seam is refused naming the key most likely to fix it."""
    from .seams.from_scene import build_seam

    pos = (-MAX_POSITION_MM, MAX_POSITION_MM)
    n = len(parts.parts)
    prm: dict[str, Any] = {}
    key_of_failure = "type"
    if kind == "saddle":
        size = (MIN_SIZE_MM, MAX_SIZE_MM)
        prm["main_radius"] = r.number("seam", se, "main_radius_mm", None, *size) * 1e-3
        prm["branch_radius"] = r.number("seam", se, "branch_radius_mm", None, *size) * 1e-3
        prm["branch_offset"] = r.number("seam", se, "branch_offset_mm", 0.0,
                                        -MAX_SIZE_MM, MAX_SIZE_MM) * 1e-3
        b = r.number("seam", se, "branch_angle_deg", 90.0, 1.0, 179.0)
        prm["branch_angle"] = float(np.deg2rad(b))
        if abs(prm["branch_offset"]) + prm["branch_radius"] >= prm["main_radius"]:
            raise r.fail("seam", f"|branch_offset_mm| + branch_radius_mm = "
                         f"{(abs(prm['branch_offset']) + prm['branch_radius']) * 1e3:g} must be "
                         f"less than main_radius_mm = {prm['main_radius'] * 1e3:g} (the branch "
                         "must sit on the main pipe)", "branch_radius_mm")
    elif kind == "mesh_intersection":
        if n < 2:
            raise r.fail("seam", "mesh_intersection needs two workpiece parts, [workpiece] parts "
                         f"has {n}", "type")
        ij = se.get("parts", [0, 1])
        if not isinstance(ij, list) or len(ij) != 2 or any(
                isinstance(x, bool) or not isinstance(x, int) or not 0 <= x < n for x in ij) \
                or ij[0] == ij[1]:
            raise r.fail("seam", f"parts must be two different indices into [workpiece] parts "
                         f"(0..{n - 1}), got {_show(ij)}", "parts")
        prm["parts"] = (int(ij[0]), int(ij[1]))
        if "near_mm" in se:
            prm["near"] = r.vector("seam", se, "near_mm", 3, None, *pos) * 1e-3
        key_of_failure = "parts"
    elif kind == "polyline":
        prm["csv"] = r.file("seam", se, "csv")
        prm["closed"] = r.boolean("seam", se, "closed", False)
        key_of_failure = "csv"
    else:  # mesh_edge
        prm["part"] = _part_index(r, se, "part", 0, n)
        prm["sharp_angle_deg"] = r.number("seam", se, "sharp_angle_deg", 30.0, 1.0, 179.0)
        prm["corner_angle_deg"] = r.number("seam", se, "corner_angle_deg", 45.0, 1.0, 179.0)
        if "loop" in se and "near_mm" in se:
            raise r.fail("seam", "give either loop or near_mm to pick the edge loop, not both",
                         "loop")
        if "near_mm" in se:
            prm["near"] = r.vector("seam", se, "near_mm", 3, None, *pos) * 1e-3
            key_of_failure = "near_mm"
        else:
            prm["loop"] = r.integer("seam", se, "loop", 0, 0, 10_000)
            key_of_failure = "loop"
    if kind != "saddle":
        # the spline through the points: 0 interpolates (exact data), > 0 is the points' noise
        # per coordinate (mm) and their normals' (deg): a penalised smoothing spline
        prm["smoothing"] = r.number("seam", se, "smoothing_mm", 0.0, 0.0, 100.0) * 1e-3
        prm["normal_smoothing"] = float(np.deg2rad(r.number("seam", se, "normal_smoothing_deg",
                                                            0.0, 0.0, 45.0)))
    pieces = r.integer("seam", se, "pieces", 1, 1, MAX_PIECES)
    start = None
    if "start_near_mm" in se:
        start = r.vector("seam", se, "start_near_mm", 3, None, *pos) * 1e-3
    spec = SeamSpec(type=kind, params=prm, pieces=pieces, start_near=start,
                    reverse=r.boolean("seam", se, "reverse", False), name=kind)
    try:
        seam = build_seam(spec, parts, list(parts.meshes))
    except InputError as exc:
        msg = str(exc)
        key = "start_near_mm" if "start_near_mm" in msg else key_of_failure
        raise r.fail("seam", f"{kind}: {msg}", key) from None
    return spec, seam
