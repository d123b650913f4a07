"""The two-robot cell's own scene tables: ``[robots]``, ``[tools]``, ``[workpiece]`` (the bent
pipe, or a mesh via the shared reader), ``[seam]`` (the mitre oval, or a geometry seam via the
shared reader) and ``[weld]``.

:func:`read` validates them into a :class:`ZhangRead` (numbers in SI, files checked to exist);
:func:`resolve` does the domain work (the three-point calibration, loading the meshes, building
the seam) and returns the task the planner takes, :class:`ZhangScene`. Frames as in the paper:
``T_R1_R2`` is R2 in R1, ``T_E1_T1`` the torch tip in r1's flange, ``T_E2_T2`` the grip in r2's,
``T_T2_u`` the work frame u in the grip frame T2.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ... import transforms as tf
from ...errors import InputError
from ...kinematics.branches import LIMIT_TOL
from ...planning.angle_table import ANGLE_DEG as TABLE_ANGLE_DEG, KNOTS as TABLE_KNOTS, \
    AngleTable
from ...planning.weave import WeaveSpec
from ...scenefile.weave import WEAVE_KEYS, read_weave
from ...scenefile.envelope import Envelope
from ...scenefile.passes import PASS_KEYS, PassSpec, pass_schedules, read_passes
from ...scenefile.geometry import (GEOMETRY_SEAM_KEYS, MESH_WORKPIECE_KEYS, GeometrySeamRead,
                                   read_geometry_seam, read_mesh_parts, resolve_geometry_seam,
                                   resolve_mesh_parts)
from ...scenefile.reader import (ANGLE_DEG, POS_MM, SIZE_MM, TOOL_MM, MAX_SIZE_MM, SceneReader,
                                 check_type_keys, pose_mm_deg, show)
from ...seams.from_scene import GEOMETRY_SEAM_TYPES, MeshPartsSpec, SceneSeam, SeamSpec
from ...robots.source import RobotSource
from ...scenefile.robot import LINK_KEYS, link_options, robot_source

CELL = "zhang2012"
#: [workpiece] types of this cell and the [seam] types each takes
WORKPIECE_TYPES = ("bent_pipe", "mesh")
SEAM_TYPES = ("mitre_oval",) + GEOMETRY_SEAM_TYPES
#: this cell's own tables and their keys (the envelope's are in scenefile.envelope)
TABLES: dict[str, set[str]] = {
    "robots": {"model", "calibration", "tool1_mm", "tool2_mm", "T_R1_R2_xyz_mm", "T_R1_R2_rpy_deg",
               "T_R1_R2_error_xyz_mm", "T_R1_R2_error_rpy_deg",
               "r1_home_deg", "r2_home_deg", "pedestal_height_mm", "floor_z_mm",
               "r1_model", "r2_model", "base_link", "tool_link", "package_path",
               "r1_base_link", "r1_tool_link", "r1_package_path", "r2_base_link",
               "r2_tool_link", "r2_package_path", "opw", "r1_opw", "r2_opw"},
    "tools": {"torch_xyz_mm", "torch_rpy_deg", "gripper_xyz_mm", "gripper_rpy_deg"},
    "workpiece": {"type", "bend_radius_mm", "diameter_mm", "wall_mm", "mitre_angles_deg",
                  "straight_length_mm", "T2_in_u_xyz_mm", "T2_in_u_rpy_deg",
                  "grip_diameter_mm"} | MESH_WORKPIECE_KEYS,
    "seam": {"type", "mitre", "alpha_deg", "arcs"}.union(*GEOMETRY_SEAM_KEYS.values()),
    "weld": {"spot_mm", "travel_yaw_deg", "speed_mm_s", "travel_angle_deg", "work_angle_deg",
             "torch_roll_deg", "ramp_s", "lift_mm", "angle_table"},
    "weave": WEAVE_KEYS,
    "passes": PASS_KEYS,
}
_GRIP_KEYS = {"T2_in_u_xyz_mm", "T2_in_u_rpy_deg"}
_WORKPIECE_KEYS = {
    "bent_pipe": {"type", "bend_radius_mm", "diameter_mm", "wall_mm", "mitre_angles_deg",
                  "straight_length_mm"} | _GRIP_KEYS,
    "mesh": MESH_WORKPIECE_KEYS | {"grip_diameter_mm"} | _GRIP_KEYS,
}
_SEAM_KEYS = {"mitre_oval": {"type", "mitre", "alpha_deg", "arcs"}, **GEOMETRY_SEAM_KEYS}
#: the largest calibration error a scene may give (mm, deg per axis): a tolerance, not a placement
BASE_ERROR_MM, BASE_ERROR_DEG = 50.0, 5.0
#: the arm's default joint accelerations (deg/s^2), one arm's six joints (both arms)
DEFAULT_ACCEL_DEG_S2 = [180.0, 180.0, 180.0, 220.0, 220.0, 400.0]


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
    weave: WeaveSpec | None = None
    #: the pass's offset of the torch tip from the seam in the seam frame (m): lateral across
    #: the groove (the weave's direction), vertical along the surface normal ([[passes]])
    offset: tuple[float, float] = (0.0, 0.0)
    #: [weld.angle_table]: work / travel angle along the seam (planning/angle_table.py)
    angle_table: AngleTable | None = None


@dataclass(frozen=True)
class ZhangScene(Envelope):
    """A complete two-robot welding task of the Zhang & Ouyang cell, resolved (SI)."""

    cell: ClassVar[str] = CELL

    #: where each robot comes from (a registered name or a URDF file): r1 torch, r2 part
    robot1: RobotSource
    robot2: RobotSource
    T_R1_R2: np.ndarray
    T_R1_R2_source: str
    T_E1_T1: np.ndarray
    T_E2_T2: np.ndarray
    T_T2_u: np.ndarray
    pipe: PipeSpec | None             # the bent pipe (None for a mesh workpiece)
    seam_index: int
    seam_alpha: float
    weld: WeldSpec
    floor_z: float
    pedestal_height: float
    home: dict[str, np.ndarray | None] = field(default_factory=dict)
    workpiece_type: str = "bent_pipe"
    #: a mesh workpiece ([workpiece] type = "mesh"): files, scale, part frame in u, grip, wall
    parts: MeshPartsSpec | None = None
    #: a seam from geometry ([seam] type saddle, mesh_intersection, polyline, mesh_edge): the
    #: table as read, and the seam built from it (pieces welded as weld.arcs = 1..pieces)
    seam_spec: SeamSpec | None = None
    seam: SceneSeam | None = None
    #: the calibration error: the real R2 base is T_R1_R2_error @ T_R1_R2 (a pose in R1). The
    #: planner uses T_R1_R2 (what the cell was calibrated to); the MuJoCo cell is built at the
    #: real base, so the checks measure what the error does to the weld
    T_R1_R2_error: np.ndarray = field(default_factory=lambda: np.eye(4))

    @property
    def T_R1_R2_true(self) -> np.ndarray:
        """R2's base in R1 as the simulated cell has it (T_R1_R2 with the error applied)."""
        return self.T_R1_R2_error @ self.T_R1_R2
    #: ``[[passes]]`` (scenefile/passes.py): the weld passes in order; () for one plain pass
    passes: tuple[PassSpec, ...] = ()

    @property
    def robot_model(self) -> str:
        """r1's model name (or URDF file name); see robot1 / robot2."""
        return self.robot1.label

    @property
    def arms(self) -> tuple:
        """The kinematic models of r1 and r2 (cached by their sources)."""
        return self.robot1.load(), self.robot2.load()


@dataclass(frozen=True)
class Calibration:
    """``[robots] calibration``: the touch-point CSV and the two calibration tools (m)."""

    csv: Path
    tool1: np.ndarray
    tool2: np.ndarray


@dataclass(frozen=True, eq=False)
class ZhangRead:
    """The cell's tables as read and validated, before resolving: every field of
    :class:`ZhangScene` except those resolving fills (``T_R1_R2`` when calibrated, the loaded
    meshes, the built seam); ``source`` names file, line and key in resolving's messages."""

    source: SceneReader
    fields: dict[str, Any]
    calibration: Calibration | None
    seam_read: GeometrySeamRead | None


def read(r: SceneReader, env: Envelope) -> ZhangRead:
    """Validate the cell's tables (InputError naming file, line, table and key)."""
    from ... import robots as robot_registry

    rb = r.table("robots")
    sources = _robot_sources(r, rb, robot_registry.names(cell=CELL))
    calibration, T12, src = _base_frame(r, rb)
    home = {k: _home(r, rb, k, s.load(), s.label) for k, s in zip(("r1", "r2"), sources)}
    tl = r.table("tools")
    T_E1_T1 = pose_mm_deg(r.vector("tools", tl, "torch_xyz_mm", 3, [0, 0, 303], *TOOL_MM),
                          r.vector("tools", tl, "torch_rpy_deg", 3, [0, -45, 0], *ANGLE_DEG))
    T_E2_T2 = pose_mm_deg(r.vector("tools", tl, "gripper_xyz_mm", 3, [0, 0, 210], *TOOL_MM),
                          r.vector("tools", tl, "gripper_rpy_deg", 3, [0, 0, 0], *ANGLE_DEG))
    wp = r.table("workpiece")
    wtype = r.choice("workpiece", wp, "type", "bent_pipe", WORKPIECE_TYPES, "workpiece type")
    check_type_keys(r, "workpiece", wp, wtype, _WORKPIECE_KEYS)
    pipe, parts, mitres = _workpiece(r, wp, wtype)
    T_u_T2 = pose_mm_deg(r.vector("workpiece", wp, "T2_in_u_xyz_mm", 3, None, *POS_MM),
                         r.vector("workpiece", wp, "T2_in_u_rpy_deg", 3, [0, 0, 0], *ANGLE_DEG))
    mitre, alpha, arcs, seam_read = _seam(r, wtype, len(mitres), parts)
    floor = _floor(r, rb, sources)
    if T12 is not None:
        _check_pedestals(r, T12, floor["floor_z"], "T_R1_R2_xyz_mm", sources[1])
    weld = _weld(r, arcs)
    T_err = pose_mm_deg(r.vector("robots", rb, "T_R1_R2_error_xyz_mm", 3, [0, 0, 0],
                                 -BASE_ERROR_MM, BASE_ERROR_MM),
                        r.vector("robots", rb, "T_R1_R2_error_rpy_deg", 3, [0, 0, 0],
                                 -BASE_ERROR_DEG, BASE_ERROR_DEG))
    passes = read_passes(r, env.schedule, lambda table, d: read_weave(r, table, d))
    _check_passes(r, env.schedule, passes, weld)
    fields = dict(
        env.fields(), robot1=sources[0], robot2=sources[1], T_R1_R2=T12, T_R1_R2_source=src, T_E1_T1=T_E1_T1,
        T_E2_T2=T_E2_T2, T_T2_u=tf.inv(T_u_T2), pipe=pipe, seam_index=mitre, T_R1_R2_error=T_err,
        seam_alpha=float(alpha), weld=weld, passes=passes,
        **floor,
        home=home, workpiece_type=wtype, parts=parts,
        seam_spec=None if seam_read is None else seam_read.spec)
    if passes:  # the whole plan's schedule: <pass>_weld_arc<k> of every pass
        fields["schedule"] = pass_schedules(passes, weld.arcs)
    return ZhangRead(source=r, fields=fields, calibration=calibration, seam_read=seam_read)


def resolve(rd: ZhangRead) -> ZhangScene:
    """Calibrate T_R1_R2 (when a touch-point file is named), load the mesh parts, check the
    grip, build the geometry seam."""
    r, f = rd.source, dict(rd.fields)
    if rd.calibration is not None:
        f["T_R1_R2"], f["T_R1_R2_source"] = _calibrate(r, rd.calibration, f["robot1"],
                                                       f["robot2"])
        _check_pedestals(r, f["T_R1_R2"], f["floor_z"], "calibration", f["robot2"])
    if f["parts"] is not None:
        f["parts"] = resolve_mesh_parts(r, f["parts"])
        if f["parts"].grip_diameter is None:
            _check_grip(r, f["parts"], tf.inv(f["T_T2_u"]))
        f["seam"] = resolve_geometry_seam(r, rd.seam_read, f["parts"])
    return ZhangScene(**f)


# ----------------------------------------------------------------------------- steps of read
def _robot_sources(r: SceneReader, rb: dict[str, Any], registered: list[str]
                   ) -> tuple[RobotSource, RobotSource]:
    """r1's and r2's robot: ``r<k>_model`` or ``model`` (default zhang2012_arm), a registered
    name or a ``.urdf`` file relative to the scene file, with ``[r<k>_]base_link``,
    ``[r<k>_]tool_link`` and ``[r<k>_]package_path`` for a file (each robot's own key first)."""
    out = []
    for k in ("r1", "r2"):
        key = _robot_key(r, rb, k)
        opt = link_options(r, "robots", rb, {
            name: f"{k}_{name}" if f"{k}_{name}" in rb else name for name in LINK_KEYS})
        out.append(robot_source(r, "robots", rb, key, "zhang2012_arm", registered, opt,
                                opw=key.endswith("opw"), name=f"{k}_opw",
                                cell="the two-robot cell"))
    return out[0], out[1]


def _robot_key(r: SceneReader, rb: dict[str, Any], k: str) -> str:
    """Which key gives robot ``k``: its own ``<k>_model`` / ``<k>_opw``, else the shared
    ``model`` / ``opw`` (default ``model``); two at the same level are refused."""
    for keys in ((f"{k}_model", f"{k}_opw"), ("model", "opw")):
        given = [kk for kk in keys if kk in rb]
        if len(given) == 2:
            raise r.fail("robots", f"give either {keys[0]} or {keys[1]}, not both", keys[1])
        if given:
            return given[0]
    return "model"


def _base_frame(r: SceneReader, rb: dict[str, Any]
                ) -> tuple[Calibration | None, np.ndarray | None, str]:
    """R2's base in R1: a calibration to run at resolve, or the pose given in the scene."""
    if "calibration" in rb and ("T_R1_R2_xyz_mm" in rb or "T_R1_R2_rpy_deg" in rb):
        raise r.fail("robots", "give either calibration or T_R1_R2_xyz_mm/_rpy_deg, not both",
                     "calibration")
    if "calibration" in rb:
        cal = Calibration(
            csv=r.file("robots", rb, "calibration"),
            tool1=r.vector("robots", rb, "tool1_mm", 3, [0.0, 0.0, 303.0], *TOOL_MM) * 1e-3,
            tool2=r.vector("robots", rb, "tool2_mm", 3, [0.0, 0.0, 210.0], *TOOL_MM) * 1e-3)
        return cal, None, ""
    for k in ("tool1_mm", "tool2_mm"):
        if k in rb:
            raise r.fail("robots", f"{k} is the calibration tool and only applies with "
                         "calibration", k)
    if "T_R1_R2_xyz_mm" not in rb:
        raise r.fail("robots", 'missing key "T_R1_R2_xyz_mm": give Robot2\'s base in R1 '
                     "(T_R1_R2_xyz_mm, T_R1_R2_rpy_deg) or a calibration file")
    T12 = pose_mm_deg(r.vector("robots", rb, "T_R1_R2_xyz_mm", 3, None, *POS_MM),
                      r.vector("robots", rb, "T_R1_R2_rpy_deg", 3, [0, 0, 0], *ANGLE_DEG))
    return None, T12, "given in the scene"


def _floor(r: SceneReader, rb: dict[str, Any], sources: tuple[RobotSource, RobotSource]
           ) -> dict[str, float]:
    """``[robots] floor_z_mm`` and ``pedestal_height_mm`` (m): robot 1's base frame is the
    world frame, so the pedestal height is -floor_z; either key gives the other, and when both
    are given they must agree. Robot 1's base must stand high enough for its pedestal."""
    has_floor, has_ped = "floor_z_mm" in rb, "pedestal_height_mm" in rb
    floor_z = r.number("robots", rb, "floor_z_mm", -1300.0, *POS_MM) * 1e-3
    ped = r.number("robots", rb, "pedestal_height_mm", -floor_z * 1e3, positive=True,
                   hi=POS_MM[1]) * 1e-3
    if has_ped and not has_floor:
        floor_z = -ped
    elif has_ped and abs(ped + floor_z) > 1e-6:
        raise r.fail("robots", f"pedestal_height_mm = {ped * 1e3:g} disagrees with floor_z_mm "
                     f"= {floor_z * 1e3:g}: robot 1's base frame is the world frame, so "
                     "pedestal_height_mm must be -floor_z_mm (or give only one of them)",
                     "pedestal_height_mm")
    need = _pedestal_min_height(sources[0])
    if need is not None and -floor_z < need:
        key = "floor_z_mm" if has_floor or not has_ped else "pedestal_height_mm"
        raise r.fail("robots", f"{key}: robot 1's base frame is {-floor_z * 1e3:g} mm above the "
                     f"floor (floor_z_mm = {floor_z * 1e3:g}); its pedestal needs at least "
                     f"{need * 1e3:g} mm (give floor_z_mm below {-need * 1e3:g})", key)
    return {"floor_z": floor_z, "pedestal_height": -floor_z}


def _pedestal_min_height(source: RobotSource) -> float | None:
    """The least height (m) of a base frame above the floor that the arm's pedestal takes (as
    the cell's model fits it: the turret's underside, or the base frame of an arm without a
    pedestal of its own, plus 50 mm); None when the arm's model file is missing (scene check
    and run report that)."""
    from ...resources import MissingResourceError
    from .model import pedestal_top

    if not source.is_registered:  # a URDF or OPW arm stands on its base frame (converting
        # it here is slow)
        return 0.05
    try:
        return -pedestal_top(source.mjcf()) + 0.05
    except MissingResourceError:
        return None


#: the most robot 2's base z axis may lean off vertical and still stand on a floor pedestal
MAX_BASE_TILT = np.deg2rad(5.0)


def _check_pedestals(r: SceneReader, T12: np.ndarray, floor_z: float, key: str,
                     robot2: RobotSource) -> None:
    """Robot 2 (``T12``, R2 in R1) must stand upright on a floor pedestal at ``floor_z`` (m):
    its base z axis within 5 deg of vertical and its base frame high enough above the floor."""
    if T12[2, 2] < np.cos(MAX_BASE_TILT):
        raise r.fail("robots", f"{key}: robot 2's base z axis {T12[:3, 2].round(4).tolist()} is "
                     f"more than {np.rad2deg(MAX_BASE_TILT):g} deg off vertical: it cannot stand "
                     "on a floor pedestal", "T_R1_R2_rpy_deg" if key != "calibration" and
                     "T_R1_R2_rpy_deg" in r.data.get("robots", {}) else key)
    need = _pedestal_min_height(robot2)
    height = (T12[2, 3] - floor_z) / T12[2, 2]
    if need is not None and height < need:
        raise r.fail("robots", f"{key}: robot 2's base frame is only {height * 1e3:.1f} mm above "
                     f"the floor (floor_z_mm = {floor_z * 1e3:g}); its pedestal needs at least "
                     f"{need * 1e3:g} mm", key)


def _home(r: SceneReader, rb: dict[str, Any], k: str, arm, model: str) -> np.ndarray | None:
    """``[robots] r1_home_deg`` / ``r2_home_deg`` (rad), within the arm's joint ranges."""
    key = f"{k}_home_deg"
    if key not in rb:
        return None
    q_deg = r.vector("robots", rb, key, arm.n)
    q = np.deg2rad(q_deg)
    lo, hi = arm.limits.lower, arm.limits.upper
    bad = np.flatnonzero((q < lo - LIMIT_TOL) | (q > hi + LIMIT_TOL))
    if len(bad):
        j = int(bad[0])
        raise r.fail("robots", f"{key}: joint {j + 1} = {q_deg[j]:g} deg is outside its "
                     f"range [{np.rad2deg(lo[j]):g}, {np.rad2deg(hi[j]):g}] deg ({model})", key)
    return q


def _workpiece(r: SceneReader, wp: dict[str, Any], wtype: str
               ) -> tuple[PipeSpec | None, MeshPartsSpec | None, np.ndarray]:
    """The bent pipe (and its mitre angles, rad) or the mesh parts (not loaded yet)."""
    if wtype == "mesh":
        grip = None
        if "grip_diameter_mm" in wp:
            grip = r.number("workpiece", wp, "grip_diameter_mm", None, *SIZE_MM) * 1e-3
        return None, read_mesh_parts(r, wp, grip_diameter=grip), np.zeros(0)
    mitres = r.vector("workpiece", wp, "mitre_angles_deg", 3, [15, 45, 75])
    if not np.all(np.diff(mitres) > 0) or mitres[0] <= 0 or mitres[-1] >= 90:
        raise r.fail("workpiece", "mitre_angles_deg must increase strictly within (0, 90), "
                     f"got {show(wp.get('mitre_angles_deg'))}", "mitre_angles_deg")
    pipe = PipeSpec(
        bend_radius=r.number("workpiece", wp, "bend_radius_mm", 300, *SIZE_MM) * 1e-3,
        diameter=r.number("workpiece", wp, "diameter_mm", 200, *SIZE_MM) * 1e-3,
        wall=r.number("workpiece", wp, "wall_mm", 8, 0.1, MAX_SIZE_MM) * 1e-3,
        mitre_angles=tuple(np.deg2rad(mitres)),
        straight_length=r.number("workpiece", wp, "straight_length_mm", 400, *SIZE_MM) * 1e-3,
    )
    d_mm, r_mm, w_mm = pipe.diameter * 1e3, pipe.bend_radius * 1e3, pipe.wall * 1e3
    if pipe.diameter / 2 >= pipe.bend_radius:
        raise r.fail("workpiece", f"diameter_mm ({d_mm:g}) must be smaller than twice "
                     f"bend_radius_mm ({r_mm:g})", "diameter_mm")
    if pipe.wall >= pipe.diameter / 2:
        raise r.fail("workpiece", f"wall_mm ({w_mm:g}) must be smaller than half of "
                     f"diameter_mm ({d_mm:g})", "wall_mm")
    from .model import BentPipe   # the model's own checks (the mitred bend's geometry)

    try:
        BentPipe(bend_radius=pipe.bend_radius, diameter=pipe.diameter, wall=pipe.wall,
                 mitre_angles=pipe.mitre_angles, straight_length=pipe.straight_length)
    except InputError as exc:
        raise r.fail("workpiece", f"mitre_angles_deg = {show(wp.get('mitre_angles_deg'))}: "
                     f"{exc}", "mitre_angles_deg") from None
    return pipe, None, mitres


def _seam(r: SceneReader, wtype: str, n_mitres: int, parts: MeshPartsSpec | None
          ) -> tuple[int, float, list[int], GeometrySeamRead | None]:
    """The mitre oval (mitre, alpha rad, arcs) or a geometry seam (welded in its pieces)."""
    se = r.table("seam")
    stype = r.choice("seam", se, "type", "mitre_oval" if wtype == "bent_pipe" else None,
                     SEAM_TYPES, "seam type")
    if (stype == "mitre_oval") != (wtype == "bent_pipe"):
        raise r.fail("seam", f"type {show(stype)} does not fit [workpiece] type "
                     f"{show(wtype)}: the bent pipe takes mitre_oval, a mesh workpiece "
                     f"{', '.join(GEOMETRY_SEAM_TYPES)}", "type")
    check_type_keys(r, "seam", se, stype, _SEAM_KEYS)
    if stype != "mitre_oval":
        assert parts is not None
        gs = read_geometry_seam(r, se, stype, len(parts.parts))
        return 1, 0.0, list(range(1, gs.spec.pieces + 1)), gs
    mitre = r.integer("seam", se, "mitre", 2, 1, n_mitres)
    arcs = se.get("arcs", [1, 2])
    if not isinstance(arcs, list) or not arcs or any(
            isinstance(a, bool) or not isinstance(a, int) or a not in (1, 2) for a in arcs) \
            or len(set(arcs)) != len(arcs):
        raise r.fail("seam", f"arcs must be a non-empty list of distinct arcs from [1, 2], "
                     f"got {show(arcs)}", "arcs")
    # alpha: half the angle between the axes of the sections meeting at the mitre (15 deg
    # for the paper's four-section bend with mitres at 15, 45, 75 deg)
    alpha = np.deg2rad(r.number("seam", se, "alpha_deg", 15.0, lo=0.0, hi=45.0))
    return mitre, float(alpha), arcs, None


def _weld(r: SceneReader, arcs: list[int]) -> WeldSpec:
    wd = r.table("weld")
    return WeldSpec(
        spot=r.vector("weld", wd, "spot_mm", 3, None, *POS_MM) * 1e-3,
        travel_yaw=np.deg2rad(r.number("weld", wd, "travel_yaw_deg", 0.0, *ANGLE_DEG)),
        speed=r.number("weld", wd, "speed_mm_s", lo=0.1, hi=500.0) * 1e-3,
        travel_angle=np.deg2rad(r.number("weld", wd, "travel_angle_deg", 0.0, lo=-45, hi=45)),
        work_angle=np.deg2rad(r.number("weld", wd, "work_angle_deg", 0.0, lo=-45, hi=45)),
        torch_roll=np.deg2rad(r.number("weld", wd, "torch_roll_deg", 0.0, *ANGLE_DEG)),
        ramp=r.number("weld", wd, "ramp_s", 1.0, lo=0.0, hi=30.0),
        lift=r.number("weld", wd, "lift_mm", 80.0, lo=1.0, hi=1000.0) * 1e-3,
        arcs=tuple(int(a) for a in arcs),
        weave=read_weave(r),
        angle_table=_angle_table(r, wd),
    )


def _check_passes(r: SceneReader, schedule, passes: tuple[PassSpec, ...], weld: WeldSpec
                  ) -> None:
    """With ``[[passes]]``: each pass's shifted angles within [weld]'s range, each
    ``[[schedule.segments]]`` entry naming a pass's weld segment ``<pass>_weld_arc<k>``."""
    arcs = weld.arcs
    if not passes:
        return
    if weld.angle_table is not None:
        raise r.fail("passes", "[[passes]] with a [weld.angle_table] is not supported yet: "
                     "give the passes constant angle shifts, or weld the table in one pass",
                     None)
    for p in passes:  # the shifted angles stay within [weld]'s range
        for key, base, shift in (("work_angle_shift_deg", weld.work_angle, p.work_shift),
                                 ("travel_angle_shift_deg", weld.travel_angle, p.travel_shift)):
            if abs(base + shift) > np.deg2rad(45.0) + 1e-12:
                raise r.fail("passes", f"pass {p.name}: {key} takes the angle to "
                             f"{np.rad2deg(base + shift):g} deg, beyond [weld]'s -45..45", key)
    known = [f"{p.name}_weld_arc{k}" for p in passes for k in arcs]
    for name in schedule.segments:
        if name not in known:
            raise r.fail("schedule.segments", f"segment {show(name)} is not a weld segment of "
                         f"the passes (with [[passes]]: {', '.join(known)})", "segment")


#: the keys of [weld.angle_table]
ANGLE_TABLE_KEYS = {"s_mm", "fraction", "work_angle_deg", "travel_angle_deg", "periodic"}


def _knot_list(r: SceneReader, where: str, d: dict, key: str, lo: float, hi: float | None
               ) -> np.ndarray:
    """A list of numbers of [weld.angle_table] within lo..hi."""
    v = d[key]
    if not isinstance(v, list) or not (TABLE_KNOTS[0] <= len(v) <= TABLE_KNOTS[1]):
        raise r.fail(where, f"{key} must be a list of {TABLE_KNOTS[0]}-{TABLE_KNOTS[1]} "
                     f"numbers, got {show(v)}", key)
    return r.vector(where, d, key, len(v), lo=lo, hi=hi)


def _angle_table(r: SceneReader, wd: dict) -> AngleTable | None:
    """``[weld.angle_table]`` (planning/angle_table.py): knots ``s_mm`` (arc length along the
    welded seam) or ``fraction`` (of its length), ``work_angle_deg`` and / or
    ``travel_angle_deg`` (one value per knot; a list not given holds [weld]'s angle),
    ``periodic`` (a closed loop); none without the table."""
    if "angle_table" not in wd:
        return None
    where = "weld.angle_table"
    d = wd["angle_table"]
    if not isinstance(d, dict):
        raise r.fail("weld", f"angle_table must be a table, got {show(d)}", "angle_table")
    r.check_keys(where, d, ANGLE_TABLE_KEYS)
    if ("s_mm" in d) == ("fraction" in d):
        raise r.fail(where, "give exactly one of s_mm and fraction", "s_mm")
    if "work_angle_deg" not in d and "travel_angle_deg" not in d:
        raise r.fail(where, "give work_angle_deg and / or travel_angle_deg", None)
    by_fraction = "fraction" in d
    knots = _knot_list(r, where, d, "fraction", 0.0, 1.0) if by_fraction else \
        _knot_list(r, where, d, "s_mm", 0.0, MAX_SIZE_MM) * 1e-3
    key = "fraction" if by_fraction else "s_mm"
    if np.any(np.diff(knots) <= 0.0):
        raise r.fail(where, f"{key} must increase strictly", key)
    angles = {}
    for name in ("work_angle_deg", "travel_angle_deg"):
        if name in d:
            if not isinstance(d[name], list) or len(d[name]) != len(knots):
                raise r.fail(where, f"{name} must give one angle per knot ({len(knots)}), got "
                             f"{show(d[name])}", name)
            angles[name] = np.deg2rad(r.vector(where, d, name, len(knots), lo=TABLE_ANGLE_DEG[0],
                                               hi=TABLE_ANGLE_DEG[1]))
        else:
            const = r.number("weld", wd, name, 0.0)
            angles[name] = np.full(len(knots), np.deg2rad(const))
    periodic = r.boolean(where, d, "periodic", False)
    try:
        return AngleTable(knots, angles["work_angle_deg"], angles["travel_angle_deg"],
                          by_fraction=by_fraction, periodic=periodic)
    except ValueError as exc:
        raise r.fail(where, str(exc), "periodic" if periodic else key) from None


# ----------------------------------------------------------------------------- steps of resolve
def _calibrate(r: SceneReader, cal: Calibration, robot1: RobotSource, robot2: RobotSource
               ) -> tuple[np.ndarray, str]:
    """T_R1_R2 from the touch points (the three-point method of Sect. 5.1)."""
    from ...calibration import calibrate_joints, load_touch_points

    try:
        tp = load_touch_points(cal.csv)
        res, _, _ = calibrate_joints(tp.q_r1, tp.q_r2, cal.tool1, cal.tool2, robot1.load(),
                                     robot2.load(), tp.names)
    except InputError as exc:
        msg = str(exc).removeprefix(f"{cal.csv}: ")
        raise r.fail("robots", f"calibration {cal.csv.name}: {msg}", "calibration") from None
    return res.T_R1_R2, f"calibrated from {cal.csv.name} ({res.method})"


def _check_grip(r: SceneReader, parts: MeshPartsSpec, T_u_T2: np.ndarray) -> None:
    """The gripper's jaws must close on a section of the loaded parts."""
    from .model import grip_section

    try:
        grip_section(list(parts.meshes), T_u_T2)
    except InputError as exc:
        raise r.fail("workpiece", f"{exc} (or give grip_diameter_mm)",
                     "T2_in_u_xyz_mm") from None
