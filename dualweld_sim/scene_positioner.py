"""Scene files of the robot + positioner cell (``[scene] cell = "my2019_positioner"``).

Same rules as :mod:`dualweld_sim.scene`: data only, every problem an InputError naming the file,
table and key; ``_deg`` / ``_mm`` only in key names, SI inside.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .scene import LimitsSpec, OutputSpec, _Reader

#: robot, positioner, workpiece and seam names the loader knows
ROBOTS = ("fdv8",)
POSITIONERS = ("rotary_1axis", "tilt_rotate_2axis")
WORKPIECES = ("tube", "mesh")
SEAMS = ("helix", "saddle", "mesh_intersection")

_SCHEMA: dict[str, set[str]] = {
    "scene": {"name", "description", "cell"},
    "": {"scene", "robots", "workpiece", "seam", "weld", "clik", "motion", "limits", "sim",
         "output"},
    "robots": {"robot", "positioner", "torch_tilt_deg", "robot_home_deg", "positioner_home_deg"},
    "workpiece": {"type", "radius_mm", "length_mm", "wall_mm", "parts", "scale",
                  "part_xyz_mm", "part_rpy_deg"},
    "seam": {"type", "radius_mm", "omega_deg_s", "feed_mm_s", "x0_mm", "duration_s",
             "main_radius_mm", "branch_radius_mm", "branch_offset_mm", "branch_angle_deg",
             "parts", "start_deg"},
    "weld": {"work_angle_deg", "travel_angle_deg", "ramp_s", "lift_mm", "speed_mm_s"},
    "clik": {"dt_s", "tol_mm", "tol_deg", "compare_paper_law", "paper_kp", "paper_dt_s"},
    "motion": {"max_accel_deg_s2", "transition_speed_fraction", "approach_speed_mm_s"},
    "limits": {"max_planned_seam_deviation_mm", "max_seam_deviation_mm",
               "max_downhand_deviation_deg", "max_torch_angle_deviation_deg",
               "min_clearance_mm"},
    "sim": {"timestep_s"},
    "output": {"video", "width", "height", "fps", "plots"},
}


@dataclass(frozen=True)
class HelixSpec:
    """Eq. (14) in W: radius (m), omega (rad/s), feed (m/s), x0 (m), duration (s)."""

    radius: float
    omega: float
    feed: float
    x0: float
    duration: float


@dataclass(frozen=True)
class GeometrySeamSpec:
    """A seam from geometry on a mesh workpiece: ``kind`` "saddle" (analytic branch-on-main
    intersection in the part frame: radii m, offset m, angle rad) or "mesh_intersection"
    (parts (i, j) of the workpiece); welded from ``start`` (rad round the branch) over the whole
    closed loop at ``speed`` m/s."""

    kind: str
    speed: float
    start: float = 0.0
    main_radius: float = 0.0
    branch_radius: float = 0.0
    branch_offset: float = 0.0
    branch_angle: float = np.pi / 2
    parts: tuple[int, int] = (0, 1)


@dataclass(frozen=True)
class PositionerScene:
    """A welding task of the robot + rotary positioner cell of My et al. (SI units, radians)."""

    name: str
    path: Path
    description: str
    robot: str
    positioner: str
    torch_tilt: float
    home: np.ndarray                   # (n,) rad, [J1..J6, P...]
    workpiece_radius: float
    workpiece_length: float
    workpiece_wall: float
    helix: HelixSpec
    work_angle: float
    travel_angle: float
    ramp: float
    lift: float
    dt: float
    tol_pos: float
    tol_axis: float
    compare_paper_law: bool
    paper_kp: float
    paper_dt: float
    max_accel: np.ndarray              # (7,) rad/s^2
    transition_speed_fraction: float
    approach_speed: float
    limits: LimitsSpec
    output: OutputSpec
    timestep: float
    workpiece_type: str = "tube"
    part_files: tuple[Path, ...] = ()
    part_scale: float = 1.0
    T_W_part: np.ndarray = field(default_factory=lambda: np.eye(4))
    seam: GeometrySeamSpec | None = None   # None: the helix of ``helix``


def _choice(r: _Reader, table: str, d: dict, key: str, default: str, valid: tuple[str, ...],
            what: str) -> str:
    v = r.string(table, d, key, default)
    if v not in valid:
        raise r.fail(table, f"unknown {what} {v!r}; available: {', '.join(valid)}")
    return v


class _PositionerReader(_Reader):
    """The scene reader with this cell's tables and keys."""

    def check_keys(self, table: str, d: dict, valid: set[str] | None = None) -> None:
        super().check_keys(table, d, _SCHEMA.get(table) if valid is None else valid)

    def table(self, name: str, required: bool = True, valid: set[str] | None = None) -> dict:
        return super().table(name, required, _SCHEMA.get(name) if valid is None else valid)


def load_positioner_scene(r: _Reader, p: Path) -> PositionerScene:
    """Validate the tables of a ``my2019_positioner`` scene (called by ``scene.load``)."""
    return _load(_PositionerReader(p, r.data, getattr(r, "text", None)), p)


def _load(r: _Reader, p: Path) -> PositionerScene:
    r.check_keys("", r.data)
    sc = r.table("scene", required=False)
    rb = r.table("robots", required=False)
    robot = _choice(r, "robots", rb, "robot", "fdv8", ROBOTS, "robot")
    positioner = _choice(r, "robots", rb, "positioner", "rotary_1axis", POSITIONERS,
                         "positioner")
    tilt = np.deg2rad(r.number("robots", rb, "torch_tilt_deg", -45.0, lo=-90.0, hi=90.0))
    n_p = 2 if positioner == "tilt_rotate_2axis" else 1
    if n_p == 1:
        p_home = [r.number("robots", rb, "positioner_home_deg", 0.0, lo=-1080.0, hi=1080.0)]
    else:
        p_home = r.vector("robots", rb, "positioner_home_deg", 2, [0.0, 0.0], lo=-1080.0,
                          hi=1080.0)
    home = np.deg2rad(np.concatenate([
        r.vector("robots", rb, "robot_home_deg", 6, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), p_home]))

    wp = r.table("workpiece", required=False)
    wtype = _choice(r, "workpiece", wp, "type", "tube", WORKPIECES, "workpiece type")
    if wtype == "mesh":
        return _load_mesh_cell(r, p, sc, robot, positioner, float(tilt), home, wp)
    radius = r.number("workpiece", wp, "radius_mm", 300.0, lo=10.0, hi=2000.0) * 1e-3
    length = r.number("workpiece", wp, "length_mm", 200.0, lo=1.0, hi=5000.0) * 1e-3
    wall = r.number("workpiece", wp, "wall_mm", 10.0, positive=True) * 1e-3
    if wall >= radius:
        raise r.fail("workpiece", f"wall_mm must be smaller than radius_mm "
                     f"({wall * 1e3:g} >= {radius * 1e3:g})")

    se = r.table("seam", required=False)
    if _choice(r, "seam", se, "type", "helix", SEAMS, "seam type") != "helix":
        raise r.fail("seam", "seam types saddle and mesh_intersection need [workpiece] type = "
                     "\"mesh\"", "type")
    helix = HelixSpec(
        radius=r.number("seam", se, "radius_mm", radius * 1e3, lo=10.0, hi=2000.0) * 1e-3,
        omega=np.deg2rad(r.number("seam", se, "omega_deg_s", 90.0, lo=-720.0, hi=720.0)),
        feed=r.number("seam", se, "feed_mm_s", 20.0, lo=-1000.0, hi=1000.0) * 1e-3,
        x0=r.number("seam", se, "x0_mm", 10.0, lo=0.0, hi=5000.0) * 1e-3,
        duration=r.number("seam", se, "duration_s", 8.0, lo=0.01, hi=600.0),
    )
    if abs(helix.omega) < 1e-9 and abs(helix.feed) < 1e-9:
        raise r.fail("seam", "omega_deg_s and feed_mm_s are both 0: the helix has no length")
    if abs(helix.radius - radius) > 1e-6:
        raise r.fail("seam", f"radius_mm {helix.radius * 1e3:g} is not the workpiece's "
                     f"{radius * 1e3:g}: the helix must lie on the tube's surface")
    x_end = helix.x0 + helix.feed * helix.duration
    if min(helix.x0, x_end) < 0.0 or max(helix.x0, x_end) > length:
        raise r.fail("seam", f"the helix runs from x = {helix.x0 * 1e3:g} to "
                     f"{x_end * 1e3:g} mm along the axis, outside the workpiece "
                     f"(0 .. {length * 1e3:g} mm)")

    common = _common(r)
    wd = r.table("weld", required=False)
    return PositionerScene(
        name=r.string("scene", sc, "name", p.stem), path=p.resolve(),
        description=r.string("scene", sc, "description", ""),
        robot=robot, positioner=positioner, torch_tilt=float(tilt), home=home,
        workpiece_radius=radius, workpiece_length=length, workpiece_wall=wall, helix=helix,
        **_weld(r, wd), **common)


def _weld(r: _Reader, wd: dict) -> dict:
    return dict(
        work_angle=np.deg2rad(r.number("weld", wd, "work_angle_deg", 0.0, lo=-45, hi=45)),
        travel_angle=np.deg2rad(r.number("weld", wd, "travel_angle_deg", 0.0, lo=-45, hi=45)),
        ramp=r.number("weld", wd, "ramp_s", 1.0, lo=0.0, hi=30.0),
        lift=r.number("weld", wd, "lift_mm", 50.0, lo=1.0, hi=1000.0) * 1e-3)


def _common(r: _Reader) -> dict:
    """[clik], [motion], [limits], [sim], [output]: the same for every workpiece."""
    cl = r.table("clik", required=False)
    compare = r.boolean("clik", cl, "compare_paper_law", True)
    mo = r.table("motion", required=False)
    n_p = 2 if r.data.get("robots", {}).get("positioner") == "tilt_rotate_2axis" else 1
    max_accel = np.deg2rad(r.vector("motion", mo, "max_accel_deg_s2", 6 + n_p,
                                    [300, 300, 300, 600, 600, 900] + [300] * n_p))
    if np.any(max_accel <= 0):
        raise r.fail("motion", "max_accel_deg_s2 must be > 0 for every joint")
    li = r.table("limits", required=False)
    limits = LimitsSpec(
        max_planned_seam_deviation=r.number("limits", li, "max_planned_seam_deviation_mm",
                                            0.001, positive=True) * 1e-3,
        max_seam_deviation=r.number("limits", li, "max_seam_deviation_mm", 0.5,
                                    positive=True) * 1e-3,
        max_downhand_deviation=np.deg2rad(r.number("limits", li, "max_downhand_deviation_deg",
                                                   0.5, positive=True)),
        max_torch_angle_deviation=np.deg2rad(r.number(
            "limits", li, "max_torch_angle_deviation_deg", 0.01, positive=True)),
        min_clearance=r.number("limits", li, "min_clearance_mm", 5.0, lo=0.0) * 1e-3,
    )
    sim = r.table("sim", required=False)
    out = r.table("output", required=False)
    video = r.boolean("output", out, "video", True)
    output = OutputSpec(
        video=video,
        width=int(r.number("output", out, "width", 960, lo=16, hi=7680)),
        height=int(r.number("output", out, "height", 540, lo=16, hi=4320)),
        fps=int(r.number("output", out, "fps", 30, lo=1, hi=240)),
        plots=r.boolean("output", out, "plots", True),
    )
    return dict(
        dt=r.number("clik", cl, "dt_s", 0.01, lo=1e-4, hi=0.1),
        tol_pos=r.number("clik", cl, "tol_mm", 1e-6, lo=1e-9, hi=1.0) * 1e-3,
        tol_axis=np.deg2rad(r.number("clik", cl, "tol_deg", 5.7e-8, lo=1e-10, hi=1.0)),
        compare_paper_law=compare,
        paper_kp=r.number("clik", cl, "paper_kp", 100.0, positive=True, hi=1e5),
        paper_dt=r.number("clik", cl, "paper_dt_s", 1e-3, lo=1e-5, hi=0.1),
        max_accel=max_accel,
        transition_speed_fraction=r.number("motion", mo, "transition_speed_fraction", 0.5,
                                           lo=0.01, hi=1.0),
        approach_speed=r.number("motion", mo, "approach_speed_mm_s", 50.0, lo=1.0,
                                hi=2000.0) * 1e-3,
        limits=limits, output=output,
        timestep=r.number("sim", sim, "timestep_s", 0.002, lo=1e-5, hi=0.01),
    )


def _load_mesh_cell(r: _Reader, p: Path, sc: dict, robot: str, positioner: str, tilt: float,
                    home: np.ndarray, wp: dict) -> PositionerScene:
    """A mesh workpiece on the table and a seam from its geometry."""
    from . import transforms as tf

    parts = wp.get("parts")
    if not isinstance(parts, list) or not parts or not all(isinstance(x, str) for x in parts):
        raise r.fail("workpiece", "parts must be a list of mesh file names (STL/OBJ/PLY, "
                     "relative to the scene file)", "parts")
    files = tuple(r.file("workpiece", {"parts": x}, "parts") for x in parts)
    scale = r.number("workpiece", wp, "scale", 1.0, positive=True, hi=1e3)
    T = tf.from_xyz_rpy(r.vector("workpiece", wp, "part_xyz_mm", 3, [0, 0, 0], lo=-1e4,
                                 hi=1e4) * 1e-3,
                        np.deg2rad(r.vector("workpiece", wp, "part_rpy_deg", 3, [0, 0, 0],
                                            lo=-360, hi=360)))
    se = r.table("seam", required=False)
    kind = _choice(r, "seam", se, "type", "saddle", SEAMS, "seam type")
    if kind == "helix":
        raise r.fail("seam", "a helix needs [workpiece] type = \"tube\"", "type")
    wd = r.table("weld", required=False)
    speed = r.number("weld", wd, "speed_mm_s", 10.0, lo=0.1, hi=500.0) * 1e-3
    start = np.deg2rad(r.number("seam", se, "start_deg", 0.0, lo=-360, hi=360))
    if kind == "saddle":
        main = r.number("seam", se, "main_radius_mm", lo=1.0, hi=5000.0) * 1e-3
        branch = r.number("seam", se, "branch_radius_mm", lo=1.0, hi=5000.0) * 1e-3
        offset = r.number("seam", se, "branch_offset_mm", 0.0, lo=-5000.0, hi=5000.0) * 1e-3
        angle = np.deg2rad(r.number("seam", se, "branch_angle_deg", 90.0, lo=1.0, hi=179.0))
        if abs(offset) + branch >= main:
            raise r.fail("seam", f"branch_radius_mm + |branch_offset_mm| must be smaller than "
                         f"main_radius_mm ({(abs(offset) + branch) * 1e3:g} >= "
                         f"{main * 1e3:g})", "branch_radius_mm")
        seam = GeometrySeamSpec(kind, speed, start, main, branch, offset, angle)
    else:
        ij = se.get("parts", [1, 2])
        if (not isinstance(ij, list) or len(ij) != 2 or not all(
                isinstance(k, int) and not isinstance(k, bool) and 1 <= k <= len(files)
                for k in ij) or ij[0] == ij[1]):
            raise r.fail("seam", f"parts must name two different workpiece parts by number "
                         f"1..{len(files)}, got {ij!r}", "parts")
        seam = GeometrySeamSpec(kind, speed, start, parts=(ij[0] - 1, ij[1] - 1))
    return PositionerScene(
        name=r.string("scene", sc, "name", p.stem), path=p.resolve(),
        description=r.string("scene", sc, "description", ""),
        robot=robot, positioner=positioner, torch_tilt=tilt, home=home,
        workpiece_radius=0.0, workpiece_length=0.0, workpiece_wall=0.0,
        helix=HelixSpec(0.0, 0.0, 0.0, 0.0, 0.0), **_weld(r, wd), **_common(r),
        workpiece_type="mesh", part_files=files, part_scale=scale, T_W_part=T, seam=seam)
