"""The robot + positioner cell's own scene tables: ``[robots]``, ``[workpiece]`` (the tube, or
a mesh via the shared reader), ``[seam]`` (the helix of eq. (14), or a geometry seam via the
shared reader), ``[weld]`` and ``[clik]``.

:func:`read` validates them (SI); :func:`resolve` loads the mesh parts and fixes the seam's
start. Frames: the robot base B is the world; the table frame W turns with the positioner; a
mesh workpiece's part frame is given in W.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ... import robots
from ...robots.fdv8 import POSITIONERS, RedundantCell, arm_model, make_cell
from ...robots.source import RobotSource
from ...scenefile.reader import ANGLE_DEG, TOOL_MM, pose_mm_deg
from ...scenefile.robot import LINK_KEYS, link_options, robot_source
from ...scenefile.envelope import Envelope
from ...scenefile.geometry import (GEOMETRY_SEAM_KEYS, MESH_WORKPIECE_KEYS, GeometrySeamRead,
                                   check_saddle_on_parts, read_geometry_seam, read_mesh_parts,
                                   resolve_mesh_parts)
from ...scenefile.reader import SceneReader, check_type_keys
from ...seams.from_scene import MeshPartsSpec
from ...planning.weave import WeaveSpec
from ...scenefile.weave import WEAVE_KEYS, read_weave

CELL = "my2019_positioner"
WORKPIECE_TYPES = ("tube", "mesh")
#: seam types this cell welds: the helix on the tube; on a mesh, one closed loop from geometry
SEAM_TYPES = ("helix", "saddle", "mesh_intersection")
_HELIX_KEYS = {"type", "radius_mm", "omega_deg_s", "feed_mm_s", "x0_mm", "duration_s"}
_TUBE_KEYS = {"type", "radius_mm", "length_mm", "wall_mm"}
TABLES: dict[str, set[str]] = {
    "robots": {"robot", "positioner", "torch_tilt_deg", "robot_home_deg", "positioner_home_deg",
               "robot_opw", "base_link", "tool_link", "package_path", "torch_xyz_mm",
               "torch_rpy_deg"},
    "workpiece": _TUBE_KEYS | MESH_WORKPIECE_KEYS,
    "seam": _HELIX_KEYS.union(*GEOMETRY_SEAM_KEYS.values()),
    "weld": {"work_angle_deg", "travel_angle_deg", "ramp_s", "lift_mm", "speed_mm_s"},
    "clik": {"tol_mm", "tol_deg", "compare_paper_law", "paper_kp", "paper_dt_s"},
    "weave": WEAVE_KEYS,
}
_WORKPIECE_KEYS = {"tube": _TUBE_KEYS, "mesh": MESH_WORKPIECE_KEYS}
_SEAM_KEYS = {"helix": _HELIX_KEYS, **GEOMETRY_SEAM_KEYS}
#: geometry-seam keys whose feature this cell does not offer (it welds one closed loop, whole)
_UNSUPPORTED = {"pieces": "the loop is welded whole, in one piece",
                "reverse": "the loop runs in the direction its geometry gives",
                "near_mm": "the intersection of the two parts is taken whole",
                "smoothing_mm": "mesh intersections are used as computed",
                "normal_smoothing_deg": "mesh intersections are used as computed",
                "wall_mm": "the mesh parts are solid"}


def default_accel_deg_s2(n_positioner: int) -> list[float]:
    """The default joint accelerations (deg/s^2): J1..J6, then the positioner's axes."""
    return [300.0, 300.0, 300.0, 600.0, 600.0, 900.0] + [300.0] * n_positioner


def positioner_axes(r: SceneReader) -> int:
    """How many axes the scene's positioner has (for [motion] max_accel_deg_s2)."""
    name = r.data.get("robots", {}).get("positioner") if isinstance(r.data.get("robots"),
                                                                     dict) else None
    return 2 if name == "tilt_rotate_2axis" else 1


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
    (parts (i, j) of the workpiece, from 0); welded from ``start`` (rad round the branch) over
    the whole closed loop at ``speed`` m/s."""

    kind: str
    speed: float
    start: float = 0.0
    main_radius: float = 0.0
    branch_radius: float = 0.0
    branch_offset: float = 0.0
    branch_angle: float = np.pi / 2
    parts: tuple[int, int] = (0, 1)


@dataclass(frozen=True)
class PositionerScene(Envelope):
    """A welding task of the robot + rotary positioner cell of My et al. (SI units, radians)."""

    cell: ClassVar[str] = CELL

    robot: str                         # the robot's label (registered name, URDF file name)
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
    tol_pos: float
    tol_axis: float
    compare_paper_law: bool
    paper_kp: float
    paper_dt: float
    workpiece_type: str = "tube"
    #: a mesh workpiece: files, scale, part frame in W; the meshes once resolved
    parts: MeshPartsSpec | None = None
    seam: GeometrySeamSpec | None = None   # None: the helix of ``helix``
    #: the [seam] table of a geometry seam as read (start_near_mm is resolved into seam.start)
    seam_read: GeometrySeamRead | None = None
    #: a 6-axis arm as the welding robot (a registered arm, a URDF file or an OPW table; its
    #: base frame is B) with its torch tip in its flange frame; None: the FD-V8 of the paper
    robot_source: RobotSource | None = None
    torch_tool: np.ndarray | None = None
    #: [weave] (planning/weave.py), the same table as the two-robot cell's; None: no weave
    weave: WeaveSpec | None = None

    @property
    def dt(self) -> float:
        """The plan's sample step (s): ``[motion] dt_s``."""
        return self.motion.dt

    def redundant_cell(self) -> RedundantCell:
        """The robot + positioner chain this scene plans: the FD-V8 with its torch tilt, or
        the scene's arm with its torch (``fdv8.arm_model``)."""
        robot = None
        if self.robot_source is not None:
            robot = arm_model(self.robot_source.load(), self.torch_tool, self.robot)
        return make_cell(self.torch_tilt, self.positioner, robot)


@dataclass(frozen=True, eq=False)
class PositionerRead:
    """The cell's tables as read (meshes not loaded yet); ``source`` names file, line and key
    in resolving's messages."""

    source: SceneReader
    scene: PositionerScene


def read(r: SceneReader, env: Envelope) -> PositionerRead:
    """Validate the cell's tables (InputError naming file, line, table and key)."""
    rb = r.table("robots", required=False)
    robot, source, tool = _robot(r, rb)
    positioner = r.choice("robots", rb, "positioner", "rotary_1axis", POSITIONERS, "positioner")
    tilt = float(np.deg2rad(r.number("robots", rb, "torch_tilt_deg", -45.0, lo=-90.0, hi=90.0)))
    wp = r.table("workpiece", required=False)
    wtype = r.choice("workpiece", wp, "type", "tube", WORKPIECE_TYPES, "workpiece type")
    check_type_keys(r, "workpiece", wp, wtype, _WORKPIECE_KEYS)
    se = r.table("seam", required=False)
    stype = r.choice("seam", se, "type", "helix" if wtype == "tube" else "saddle", SEAM_TYPES,
                     "seam type")
    if (stype == "helix") != (wtype == "tube"):
        raise r.fail("seam", f"seam type {stype!r} does not fit [workpiece] type {wtype!r}: "
                     "the tube takes helix, a mesh workpiece saddle or mesh_intersection",
                     "type")
    check_type_keys(r, "seam", se, stype, _SEAM_KEYS)
    common = dict(env.fields(), robot=robot, positioner=positioner, torch_tilt=tilt,
                  home=_home(r, rb, positioner), **_clik(r), robot_source=source,
                  torch_tool=tool)
    wd = r.table("weld", required=False)
    if wtype == "tube":
        return PositionerRead(r, _tube_scene(r, wp, se, wd, common))
    _refuse_unsupported(r, wp, se)
    parts = read_mesh_parts(r, wp)
    gs = read_geometry_seam(r, se, stype, len(parts.parts))
    speed = r.number("weld", wd, "speed_mm_s", 10.0, lo=0.1, hi=500.0) * 1e-3
    prm = gs.spec.params
    if stype == "saddle":
        seam = GeometrySeamSpec("saddle", speed, prm.get("start_angle", 0.0),
                                prm["main_radius"], prm["branch_radius"],
                                prm.get("branch_offset", 0.0), prm["branch_angle"])
    else:
        if gs.spec.start_near is not None:
            raise r.fail("seam", "start_near_mm: this cell starts a mesh_intersection seam where "
                         "its geometry does (supported for the saddle)", "start_near_mm")
        seam = GeometrySeamSpec("mesh_intersection", speed, parts=prm["parts"])
    return PositionerRead(r, PositionerScene(
        **common, **_weld(r, wd), workpiece_radius=0.0, workpiece_length=0.0,
        workpiece_wall=0.0, helix=HelixSpec(0.0, 0.0, 0.0, 0.0, 0.0), workpiece_type="mesh",
        parts=parts, seam=seam, seam_read=gs))


def resolve(rd: PositionerRead) -> PositionerScene:
    """Load the mesh parts (placed in W) and turn a saddle's ``start_near_mm`` into its start
    angle (the loop's point nearest it)."""
    sc = rd.scene
    if sc.parts is None:
        return sc
    parts = resolve_mesh_parts(rd.source, sc.parts)
    seam = sc.seam
    if seam is not None and seam.kind == "saddle":  # on the meshes, as the helix on its tube
        check_saddle_on_parts(rd.source, sc.seam_read.spec.params, parts)
    start_near = sc.seam_read.spec.start_near if sc.seam_read is not None else None
    if seam is not None and seam.kind == "saddle" and start_near is not None:
        seam = dataclasses.replace(seam, start=_nearest_theta(seam, start_near))
    return dataclasses.replace(sc, parts=parts, seam=seam)


# ----------------------------------------------------------------------------- steps
#: the torch of an arm robot (torch_xyz_mm, torch_rpy_deg): the tip in the flange frame
DEFAULT_TORCH_XYZ_MM = [0.0, 0.0, 303.0]
DEFAULT_TORCH_RPY_DEG = [0.0, -45.0, 0.0]
_FDV8_ONLY = ("torch_tilt_deg",)
_ARM_ONLY = ("torch_xyz_mm", "torch_rpy_deg")


def _robot(r: SceneReader, rb: dict[str, Any]
           ) -> tuple[str, RobotSource | None, np.ndarray | None]:
    """``[robots] robot`` (default fdv8: the FD-V8 with its torch, ``torch_tilt_deg``) or a
    6-axis arm: a registered arm, a ``.urdf`` file (``base_link``, ``tool_link``,
    ``package_path``) or ``robot_opw`` (an OPW table), with its torch ``torch_xyz_mm`` /
    ``torch_rpy_deg`` on the flange. Returns (label, source or None, torch tool or None)."""
    if "robot" in rb and "robot_opw" in rb:
        raise r.fail("robots", "give either robot or robot_opw, not both", "robot_opw")
    opt = link_options(r, "robots", rb, {k: k for k in LINK_KEYS})
    arms = sorted(set(robots.names(cell=CELL)) - {"fdv8"})
    name = None
    if "robot_opw" not in rb:
        name = r.string("robots", rb, "robot", "fdv8")
        if not name.lower().endswith(".urdf"):  # a registered robot: the name first
            name = r.choice("robots", rb, "robot", "fdv8", ["fdv8"] + arms, "robot")
    if name == "fdv8":
        for kk in (*opt, *_ARM_ONLY):
            if kk in rb:
                raise r.fail("robots", f"{kk} applies to an arm robot; the FD-V8 carries its "
                             "own torch (torch_tilt_deg)", kk)
        return "fdv8", None, None
    for kk in _FDV8_ONLY:
        if kk in rb:
            raise r.fail("robots", f"{kk} is the FD-V8's torch; an arm robot's torch is "
                         "torch_xyz_mm / torch_rpy_deg on its flange", kk)
    key = "robot_opw" if "robot_opw" in rb else "robot"
    src = robot_source(r, "robots", rb, key, "fdv8", ["fdv8"] + arms, opt,
                       opw=key == "robot_opw", name="robot_opw", cell=f"cell {CELL!r}")
    tool = pose_mm_deg(r.vector("robots", rb, "torch_xyz_mm", 3, DEFAULT_TORCH_XYZ_MM, *TOOL_MM),
                       r.vector("robots", rb, "torch_rpy_deg", 3, DEFAULT_TORCH_RPY_DEG,
                                *ANGLE_DEG))
    return src.label, src, tool


def _refuse_unsupported(r: SceneReader, wp: dict[str, Any], se: dict[str, Any]) -> None:
    for table, d in (("workpiece", wp), ("seam", se)):
        for key, why in _UNSUPPORTED.items():
            if key in d and not (key == "pieces" and d[key] == 1) and not (
                    key == "reverse" and d[key] is False):
                raise r.fail(table, f"{key} is not supported by cell {CELL!r}: {why}", key)


def _home(r: SceneReader, rb: dict[str, Any], positioner: str) -> np.ndarray:
    n_p = 2 if positioner == "tilt_rotate_2axis" else 1
    if n_p == 1:
        p_home = [r.number("robots", rb, "positioner_home_deg", 0.0, lo=-1080.0, hi=1080.0)]
    else:
        p_home = r.vector("robots", rb, "positioner_home_deg", 2, [0.0, 0.0], lo=-1080.0,
                          hi=1080.0)
    return np.deg2rad(np.concatenate([
        r.vector("robots", rb, "robot_home_deg", 6, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                 lo=-1080.0, hi=1080.0), p_home]))


def _clik(r: SceneReader) -> dict:
    cl = r.table("clik", required=False)
    return dict(
        tol_pos=r.number("clik", cl, "tol_mm", 1e-6, lo=1e-9, hi=1.0) * 1e-3,
        tol_axis=np.deg2rad(r.number("clik", cl, "tol_deg", 5.7e-8, lo=1e-10, hi=1.0)),
        compare_paper_law=r.boolean("clik", cl, "compare_paper_law", True),
        paper_kp=r.number("clik", cl, "paper_kp", 100.0, positive=True, hi=1e5),
        paper_dt=r.number("clik", cl, "paper_dt_s", 1e-3, lo=1e-5, hi=0.1))


def _weld(r: SceneReader, wd: dict[str, Any]) -> dict:
    return dict(
        work_angle=np.deg2rad(r.number("weld", wd, "work_angle_deg", 0.0, lo=-45, hi=45)),
        travel_angle=np.deg2rad(r.number("weld", wd, "travel_angle_deg", 0.0, lo=-45, hi=45)),
        ramp=r.number("weld", wd, "ramp_s", 1.0, lo=0.0, hi=30.0),
        lift=r.number("weld", wd, "lift_mm", 50.0, lo=1.0, hi=1000.0) * 1e-3,
        weave=read_weave(r))


def _tube_scene(r: SceneReader, wp: dict, se: dict, wd: dict, common: dict) -> PositionerScene:
    """The tube on the table and the helix of eq. (14) on its surface."""
    if "speed_mm_s" in wd:
        raise r.fail("weld", "speed_mm_s: the helix's speed follows from omega_deg_s and "
                     "feed_mm_s in [seam]", "speed_mm_s")
    radius = r.number("workpiece", wp, "radius_mm", 300.0, lo=10.0, hi=2000.0) * 1e-3
    length = r.number("workpiece", wp, "length_mm", 200.0, lo=1.0, hi=5000.0) * 1e-3
    wall = r.number("workpiece", wp, "wall_mm", 10.0, positive=True, hi=2000.0) * 1e-3
    if wall >= radius:
        raise r.fail("workpiece", f"wall_mm must be smaller than radius_mm "
                     f"({wall * 1e3:g} >= {radius * 1e3:g})", "wall_mm")
    helix = HelixSpec(
        radius=r.number("seam", se, "radius_mm", radius * 1e3, lo=10.0, hi=2000.0) * 1e-3,
        omega=np.deg2rad(r.number("seam", se, "omega_deg_s", 90.0, lo=-720.0, hi=720.0)),
        feed=r.number("seam", se, "feed_mm_s", 20.0, lo=-1000.0, hi=1000.0) * 1e-3,
        x0=r.number("seam", se, "x0_mm", 10.0, lo=0.0, hi=5000.0) * 1e-3,
        duration=r.number("seam", se, "duration_s", 8.0, lo=0.01, hi=600.0),
    )
    if abs(helix.omega) < 1e-9 and abs(helix.feed) < 1e-9:
        raise r.fail("seam", "omega_deg_s and feed_mm_s are both 0: the helix has no length",
                     "omega_deg_s")
    if abs(helix.radius - radius) > 1e-6:
        raise r.fail("seam", f"radius_mm {helix.radius * 1e3:g} is not the workpiece's "
                     f"{radius * 1e3:g}: the helix must lie on the tube's surface", "radius_mm")
    x_end = helix.x0 + helix.feed * helix.duration
    if min(helix.x0, x_end) < 0.0 or max(helix.x0, x_end) > length:
        raise r.fail("seam", f"the helix runs from x = {helix.x0 * 1e3:g} to "
                     f"{x_end * 1e3:g} mm along the axis, outside the workpiece "
                     f"(0 .. {length * 1e3:g} mm)", "x0_mm")
    return PositionerScene(**common, **_weld(r, wd), workpiece_radius=radius,
                           workpiece_length=length, workpiece_wall=wall, helix=helix)


def _nearest_theta(seam: GeometrySeamSpec, p_part: np.ndarray) -> float:
    """Theta (rad) of the saddle's point nearest ``p_part`` (m, part frame), on a 0.01 deg
    grid refined by a bounded scalar search."""
    from scipy.optimize import minimize_scalar

    from ...seams.saddle import SaddleSeam

    s = SaddleSeam(seam.main_radius, seam.branch_radius, branch_axis_offset=seam.branch_offset,
                   branch_angle=seam.branch_angle)
    grid = np.linspace(0.0, 2 * np.pi, 36000, endpoint=False)
    d = np.linalg.norm(s.point(grid) - p_part, axis=1)
    k = int(np.argmin(d))
    h = grid[1] - grid[0]
    res = minimize_scalar(lambda u: float(np.linalg.norm(s.point(np.array([u]))[0] - p_part)),
                          bounds=(grid[k] - h, grid[k] + h), method="bounded",
                          options={"xatol": 1e-12})
    return float(res.x)
