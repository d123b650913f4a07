"""The two-robot welding cell of Zhang & Ouyang (2012), assembled with ``mujoco.MjSpec``.

Robot 1 (r1) holds the torch, robot 2 (r2) grips the segmented right-angle bend. The cell is
built at run time from a :class:`ZhangCellSpec`, so every dimension comes from parameters; the
arms come from the generated ``models/zhang2012_arm/zhang2012_arm.xml``.

Frames (metres, radians): the MuJoCo world frame is robot 1's base frame R1. Robot 2's base R2
sits at ``T_R1_R2``. On each flange (site ``r<i>/flange`` = DH frame 6 of Table 1): the torch
body with site ``torch_tip`` at ``T_E1_T1`` (wire tip, z = wire direction into the work) and the
gripper body with site ``grip`` at ``T_E2_T2``. The pipe body hangs rigidly on the gripper at
``T_T2_u``; its site ``work_frame`` is the paper's frame u (bend centre, bend axis = z).

A mesh workpiece (``ZhangCellSpec.parts``: meshes already placed in u) replaces the bent pipe in
the same body ``pipe`` (so every clearance category applies to it): one visual mesh and convex
collision pieces per part (``sim/mesh_workpiece.add_mesh_workpiece``), the body's mass and inertia
those of the steel union of the parts (solid, or a sheet ``part_wall`` thick over the union's
surface); the gripper's jaws open to the part's section at the grip (:func:`grip_section`) or to
``grip_diameter``. Its geoms are ``part<k>_<file stem>_visual`` and ``part<k>_<file stem>/hull<j>``.

Names, which other modules read: joints ``r1/joint1``..``r2/joint6``, actuators
``r1/act1``..``r2/act6``, sites ``r1/flange``, ``r2/flange``, ``torch_tip``, ``grip``,
``work_frame``; bodies ``r1/base``, ``r1/link1``.., ``torch``, ``gripper``, ``pipe``; geoms
``torch/...``, ``gripper/...``, ``pipe/...``, ``floor``; cameras ``weld_cam``, ``overview``;
keyframe ``home``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from ... import resources
from ... import transforms as tf
from ...errors import InputError
from ...transforms import checked_rigid
from ...sim.environment import add_floor_and_sky, look_at, quat, set_clearance_gap
from ...sim.simulate import add_penetration_sensor

#: the generated single-arm model, a bundled file under models/ (see resources.model_file)
ARM_MODEL = "zhang2012_arm/zhang2012_arm.xml"
#: clearance reporting distance, metres: mj_collision reports every pair of collision geoms closer
#: than this (contact.dist in [0, CLEARANCE_MARGIN) is the clearance) without making it a
#: constraint. MuJoCo >= 3.10 (this is 4.x) sums the two geoms' margins and gaps: a contact is
#: active when dist < margin1 + margin2 and reported up to margin1 + margin2 + gap1 + gap2. So
#: every collision geom gets margin = 0 (constraints only on real penetration) and
#: gap = CLEARANCE_MARGIN / 2 (the old "margin = gap = 0.05" recipe would now push geoms apart
#: from 0.1 m). The value is also stored in the model as numeric "clearance_margin".
CLEARANCE_MARGIN = 0.05
TIMESTEP = 0.002
PIPE_SEGMENTS = 48             # facets around each pipe section
STEEL_DENSITY = 7850.0         # kg/m^3
TORCH_CLEARANCE = 0.005        # collision geoms stop this much before nozzle_standoff, m
CONTACT_TIP_PROUD = 0.001      # the (visual) contact tip sticks out of the nozzle this much, m
GRIPPER_PLATE = 0.02           # palm plate thickness of a gripper on a stem (long tools), m


def _mitres_deg(*deg: float) -> tuple[float, ...]:
    return tuple(float(x) for x in np.deg2rad(deg))


@dataclass(frozen=True)
class BentPipe:
    """A segmented ("lobster-back") right-angle bend in the work frame u, metres / radians.

    The bend axis is u's z axis; the centreline (a circle of radius ``bend_radius`` in u's XY
    plane) runs from polar angle 0 (point (R, 0, 0)) to 90 deg (point (0, R, 0)). The mitres cut
    it into straight sections: the end sections are tangent to the circle at 0 and 90 deg, the
    middle ones at their middle angle; neighbouring axes meet on the mitre plane at R / cos(alpha)
    from the z axis. Straight extensions of ``straight_length`` continue along the end tangents.
    """

    bend_radius: float = 0.30
    diameter: float = 0.20
    wall: float = 0.008
    mitre_angles: tuple[float, ...] = _mitres_deg(15.0, 45.0, 75.0)
    straight_length: float = 0.25
    density: float = STEEL_DENSITY

    def __post_init__(self) -> None:
        m = np.asarray(self.mitre_angles, dtype=float)
        if self.diameter <= 0 or not 0 < self.wall < self.diameter / 2:
            raise InputError(f"pipe diameter {self.diameter} m and wall {self.wall} m: need "
                             "diameter > 0 and 0 < wall < diameter / 2")
        if self.bend_radius <= self.diameter / 2:
            raise InputError(f"pipe bend_radius {self.bend_radius} m must exceed half the "
                             f"diameter ({self.diameter / 2} m)")
        if self.straight_length < 0 or self.density <= 0:
            raise InputError(f"pipe straight_length {self.straight_length} m must be >= 0 and "
                             f"density {self.density} kg/m^3 > 0")
        if m.ndim != 1 or len(m) == 0 or np.any(np.diff(m) <= 0) or m[0] <= 0 or m[-1] >= np.pi / 2:
            raise InputError(f"mitre_angles {np.rad2deg(m).tolist()} deg must increase strictly "
                             "inside (0, 90) deg")
        halves = np.diff(self.section_bounds()) / np.r_[1.0, np.full(len(m) - 1, 2.0), 1.0]
        if np.ptp(halves) > 1e-9:
            k = len(m)
            even = [float(np.rad2deg(np.pi / (4 * k) * (2 * i + 1))) for i in range(k)]
            raise InputError(f"mitre_angles {np.rad2deg(m).tolist()} deg do not make a mitred "
                             "bend (neighbouring sections' axes must meet on the mitre planes); "
                             f"with {k} mitres they are {even} deg")

    @property
    def half_angle(self) -> float:
        """alpha: half the angle between neighbouring mitres, rad (15 deg for 15/45/75)."""
        return float(self.mitre_angles[0])

    def section_bounds(self) -> np.ndarray:
        """Polar angles of the section boundaries: 0, the mitres, pi/2 (rad)."""
        return np.r_[0.0, np.asarray(self.mitre_angles, dtype=float), np.pi / 2]

    def pieces(self) -> list["PipePiece"]:
        """Every straight piece (extension, sections 1..n, extension) as meshes in u."""
        return _pipe_pieces(self)

    def seam_beads(self) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """Visual weld beads at the mitres: (name, vertices (n, 3), faces (k, 3)) in u."""
        return _seam_beads(self)


class PipePiece(NamedTuple):
    """One straight pipe piece in the work frame u (metres).

    ``solid_*``: the convex solid (outer cylinder between the two cut planes), the collision
    shape; ``shell_*``: the hollow wall, for drawing and mass properties. Faces wind outwards.
    """

    name: str
    solid_vertices: np.ndarray   # (n, 3)
    solid_faces: np.ndarray      # (k, 3) int
    shell_vertices: np.ndarray
    shell_faces: np.ndarray


@dataclass(frozen=True)
class ZhangCellSpec:
    """Parameters of the two-robot cell; 4x4 transforms in metres (frames as named in the paper).

    ``floor_z`` is the floor height in R1; every robot stands on a pedestal reaching from its
    base frame down to the floor. ``pedestal_height`` (robot 1's base-frame origin above the
    floor) is redundant with ``floor_z`` and, when given, must equal ``-floor_z``.
    """

    T_R1_R2: np.ndarray          # R2 base in R1 (= world)
    T_E1_T1: np.ndarray          # torch tool frame (wire tip, z into the work) in r1's flange
    T_E2_T2: np.ndarray          # gripper tool frame in r2's flange
    T_T2_u: np.ndarray           # work frame u in the gripper tool frame
    pipe: BentPipe = field(default_factory=BentPipe)
    floor_z: float = -1.3
    pedestal_height: float | None = None
    nozzle_standoff: float = 0.015  # contact tip to work: the nozzle ends this far before the tip
    #: a mesh workpiece instead of the bent pipe: (name, trimesh mesh in u, metres) per part
    parts: tuple = ()
    #: jaw opening (m) for a mesh workpiece; None: measured from the parts' section at T2
    grip_diameter: float | None = None
    #: wall thickness (m) for the mesh parts' mass (a steel sheet over the surface); None: solid
    part_wall: float | None = None
    #: the welding spot in R1 (3,): aim the fixed camera ``weld_cam`` at it, 35 deg up, from
    #: the side facing away from both robots' bases (a mesh part is too big for the camera that
    #: follows the bent pipe); None: that camera
    weld_view: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("T_R1_R2", "T_E1_T1", "T_E2_T2", "T_T2_u"):
            object.__setattr__(self, name, checked_rigid(name, getattr(self, name)))
        if self.pedestal_height is not None and abs(self.pedestal_height + self.floor_z) > 1e-6:
            raise InputError(f"pedestal_height {self.pedestal_height} m disagrees with floor_z "
                             f"{self.floor_z} m: robot 1's base frame is the world frame, so the "
                             "pedestal height must be -floor_z")
        if not 0 <= self.nozzle_standoff < 0.1:
            raise InputError(f"nozzle_standoff {self.nozzle_standoff} m must be in [0, 0.1)")
        for name, value in (("grip_diameter", self.grip_diameter), ("part_wall", self.part_wall)):
            if value is not None and not (np.isfinite(value) and value > 0):
                raise InputError(f"{name} {value} m must be positive")
        names = [n for n, _ in self.parts]
        if len(set(names)) != len(names) or any(not n or "/" in n for n in names):
            raise InputError(f"mesh part names {names} must be distinct, non-empty, without '/'")

    def grip(self) -> tuple[float, float]:
        """(half the jaw opening, distance from T2 to the part's surface towards the palm), m."""
        if not self.parts:
            r = self.pipe.diameter / 2
            return r, r
        if self.grip_diameter is not None:
            return self.grip_diameter / 2, self.grip_diameter / 2
        return grip_section([m for _, m in self.parts], tf.inv(self.T_T2_u))


def grip_section(meshes, T_u_T2: np.ndarray) -> tuple[float, float]:
    """The parts' section in the gripper's jaw plane (through T2, normal T2 y): (half the jaw
    opening, palm distance) in m. The jaws close along T2 x onto the section's boundary either
    side of T2 (half opening: the farther of the two, so the jaws stay outside the part); the palm
    stops short of the boundary along -T2 z. InputError if T2 is not inside the section."""
    import trimesh

    T = np.asarray(T_u_T2, dtype=float)
    o, ex, ey, ez = T[:3, 3], T[:3, 0], T[:3, 1], T[:3, 2]
    segs = []
    for m in meshes:
        s = trimesh.intersections.mesh_plane(m, plane_normal=ey, plane_origin=o)
        if len(s):
            segs.append(np.asarray(s, dtype=float))
    if not segs:
        raise InputError("the gripper's jaw plane (through the grip frame T2, normal to its y "
                         "axis) does not cut the workpiece: T2_in_u must lie inside the part")
    S = np.concatenate(segs) - o                      # (n, 2, 3)
    x, z = S @ ex, S @ ez                             # (n, 2) section coordinates

    def crossings(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Values of a where the segments cross b = 0."""
        b0, b1 = b[:, 0], b[:, 1]
        hit = (b0 >= 0) != (b1 >= 0)
        w = b0[hit] / (b0[hit] - b1[hit])
        c = np.sort(a[hit, 0] + w * (a[hit, 1] - a[hit, 0]))
        # one crossing where the line passes through a vertex or edge shared by segments
        return c[np.r_[True, np.diff(c) > 1e-7]] if len(c) else c

    cx, cz = crossings(x, z), crossings(z, x)
    left, right, below = cx[cx < 0], cx[cx >= 0], cz[cz < 0]
    if len(left) % 2 == 0 or len(right) == 0 or len(below) % 2 == 0:
        raise InputError("the grip frame T2 (T2_in_u) is not inside the workpiece's section: "
                         "the jaws need part material either side of T2 along its x axis")
    half = max(-float(left.max()), float(right.min()))
    return half, -float(below.max())


def grip_on_start_extension(pipe: BentPipe, distance: float | None = None) -> np.ndarray:
    """T_T2_u gripping the straight extension before the bend on its axis (eq. 14: a translation).

    The grip frame T2 is put on the centreline of the start extension, ``distance`` (default half
    the extension) before the bend's 0-deg end, with u's axes parallel to T2's, so the gripper's
    jaws (closing along T2 x) straddle the pipe whose axis runs along T2 y.
    """
    s = pipe.straight_length / 2 if distance is None else float(distance)
    T = np.eye(4)
    T[:3, 3] = [-pipe.bend_radius, s, 0.0]
    return T


def paper_cell(pipe: BentPipe | None = None) -> ZhangCellSpec:
    """The cell of Sect. 5: tools of eq. (16) in metres, R2 upright at (1.7, 1.65, 0) m.

    Departure: eq. (19) prints R2's z axis pointing down (an upside-down robot 2, which the
    calibration record of Table 3, z = -400 mm for both robots, contradicts); we stand R2 upright,
    turned -90 deg about z. T_T2_u grips the start extension (:func:`grip_on_start_extension`).
    """
    pipe = BentPipe() if pipe is None else pipe
    c = np.sqrt(0.5)
    T_E1_T1 = np.array([[c, 0, -c, 0], [0, 1, 0, 0], [c, 0, c, 0.303], [0, 0, 0, 1.0]])
    T_E2_T2 = np.eye(4)
    T_E2_T2[2, 3] = 0.210
    T_R1_R2 = np.array([[0, 1, 0, 1.7], [-1, 0, 0, 1.65], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    return ZhangCellSpec(T_R1_R2=T_R1_R2, T_E1_T1=T_E1_T1, T_E2_T2=T_E2_T2,
                         T_T2_u=grip_on_start_extension(pipe), pipe=pipe, floor_z=-1.3)


def build_spec(cell: ZhangCellSpec, arm_mjcf: Path | None = None,
               arms: tuple[mujoco.MjSpec, mujoco.MjSpec] | None = None) -> mujoco.MjSpec:
    """The cell as an editable ``MjSpec`` (compile it, or change it first).

    ``arms``: r1's and r2's single-arm specs (each robot's own MJCF, e.g.
    ``RobotSource.mjcf()``); default two copies of ``arm_mjcf`` (default the Table-1 arm). An
    arm without a ``pedestal`` geom (a converted URDF) gets one below its base frame."""
    if arms is None:
        if arm_mjcf is None:
            path = resources.model_file(ARM_MODEL)
        else:
            path = Path(arm_mjcf)
            if not path.is_file():
                raise InputError(f"arm model {path} not found")
        arms = (mujoco.MjSpec.from_file(str(path)), mujoco.MjSpec.from_file(str(path)))
    spec = mujoco.MjSpec()
    spec.modelname = "zhang2012_cell"
    spec.compiler.degree = False
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # as the arm model
    spec.option.gravity = [0.0, 0.0, -9.81]

    home = []
    for prefix, T, arm in (("r1/", np.eye(4), arms[0]), ("r2/", cell.T_R1_R2, arms[1])):
        add_pedestal(arm)
        home.append(np.asarray(arm.key("home").qpos, dtype=float))
        frame = spec.worldbody.add_frame(pos=T[:3, 3], quat=_quat(T[:3, :3]))
        spec.attach(arm, prefix=prefix, frame=frame)
        spec.delete(spec.key(f"{prefix}home"))
        _fit_pedestal(spec, prefix, T, cell.floor_z)

    _add_torch(spec, cell, _flange_face(spec, "r1/"))
    _add_gripper(spec, cell, _flange_face(spec, "r2/"))
    _add_pipe(spec, cell)
    _add_world(spec, cell)

    pairs = [("gripper", "pipe"), ("torch", "r1/link6"), ("gripper", "r2/link6"),
             ("world", "r1/base"), ("world", "r2/base")]
    # the tools against the body they are mounted on (a URDF tool link below link6)
    for tool, prefix in (("torch", "r1/"), ("gripper", "r2/")):
        if (tool, _flange_body(spec, prefix)) not in pairs:
            pairs.append((tool, _flange_body(spec, prefix)))
    for a, b in pairs:
        spec.add_exclude(bodyname1=a, bodyname2=b)
    set_clearance_gap(spec, CLEARANCE_MARGIN)
    add_penetration_sensor(spec)
    q_home = np.concatenate(home)
    from ...robots.urdf_mjcf import retune_servos

    for prefix in ("r1/", "r2/"):  # a converted URDF arm's servos, sized with its payload
        retune_servos(spec, prefix, q_home)
    spec.add_key(name="home", qpos=q_home, ctrl=q_home)
    return spec


def build_model(cell: ZhangCellSpec, arm_mjcf: Path | None = None) -> mujoco.MjModel:
    """The compiled cell model."""
    return build_spec(cell, arm_mjcf).compile()


# ----------------------------------------------------------------------------- helpers
_quat = quat
_look_at = look_at


def _fit_pedestal(spec: mujoco.MjSpec, prefix: str, T_base: np.ndarray, floor_z: float) -> None:
    """Stretch the arm's pedestal from its base frame down to the floor."""
    if T_base[2, 2] < np.cos(np.deg2rad(5.0)):
        raise InputError(f"robot {prefix[:-1]}'s base z axis {T_base[:3, 2].round(4).tolist()} "
                         "is not upright (more than 5 deg off vertical): it cannot stand on a "
                         "floor pedestal")
    height = (T_base[2, 3] - floor_z) / T_base[2, 2]  # along the base -z axis to the floor
    ped = spec.geom(f"{prefix}pedestal")
    top = float(ped.fromto[5])
    if height < -top + 0.05:
        raise InputError(f"robot {prefix[:-1]}'s base frame is only {height:.3f} m above the "
                         f"floor; its turret needs more than {-top + 0.05:.3f} m")
    for suffix in ("", "_visual"):
        spec.geom(f"{prefix}pedestal{suffix}").fromto = [0, 0, -height, 0, 0, top]
        plate = spec.geom(f"{prefix}pedestal_plate{suffix}")
        plate.pos = [0, 0, -height + plate.size[2]]


def _flange_face(spec: mujoco.MjSpec, prefix: str) -> float:
    """z of the physical flange face in the flange frame (the arm's ``flange_plate`` geom; 0
    for an arm without one: a URDF tool link is the flange face, ROS-Industrial's tool0), m."""
    g = spec.geom(f"{prefix}flange_plate")
    return 0.0 if g is None else float(g.fromto[5])


def _flange_body(spec: mujoco.MjSpec, prefix: str) -> str:
    """Name of the body carrying the arm's ``flange`` site (link6, or a URDF tool link)."""
    return spec.site(f"{prefix}flange").parent.name


#: pedestal of an arm without one (a converted URDF): radius and the turret's overhang, m
PEDESTAL_RADIUS = 0.2


def pedestal_top(arm: mujoco.MjSpec) -> float:
    """z (m, base frame) of the top of the arm's pedestal: its ``pedestal`` geom, else the
    base frame itself (where :func:`add_pedestal` puts one)."""
    g = arm.geom("pedestal")
    return 0.0 if g is None else float(g.fromto[5])


def add_pedestal(arm: mujoco.MjSpec) -> None:
    """Give a single-arm spec without a ``pedestal`` geom one under its base body: a cylinder
    and a floor plate (collision + visual), from 0.5 m below the base frame up to it
    (``_fit_pedestal`` stretches it to the floor)."""
    if arm.geom("pedestal") is not None:
        return
    base = arm.body("base")
    r = PEDESTAL_RADIUS
    arm.add_material(name="pedestal_grey", rgba=[0.3, 0.3, 0.32, 1.0])
    for suffix, col in (("", True), ("_visual", False)):
        kw = dict(contype=1, conaffinity=1, group=3) if col else dict(
            contype=0, conaffinity=0, group=2, material="pedestal_grey")
        g = base.add_geom(name=f"pedestal{suffix}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                          fromto=[0, 0, -0.5, 0, 0, 0.0], size=[r, 0, 0], **kw)
        g.density = 0.0
        g = base.add_geom(name=f"pedestal_plate{suffix}", type=mujoco.mjtGeom.mjGEOM_BOX,
                          pos=[0, 0, -0.5 + 0.015], size=[1.4 * r, 1.4 * r, 0.015], **kw)
        g.density = 0.0


def _material(spec: mujoco.MjSpec, name: str, rgba, **kw) -> str:
    spec.add_material(name=name, rgba=list(rgba), **kw)
    return name


def _geoms(body: mujoco.MjsBody, name: str, material: str, mass: float | None = None,
           **kw) -> None:
    """A collision geom ``name`` (group 3, carries ``mass`` kg) and its visual twin (group 2)."""
    col = body.add_geom(name=name, contype=1, conaffinity=1, group=3, **kw)
    if mass is not None:
        col.mass = mass
    vis = body.add_geom(name=f"{name}_visual", contype=0, conaffinity=0, group=2,
                        material=material, **kw)
    vis.density = 0.0


def _visual(body: mujoco.MjsBody, name: str, material: str, **kw) -> None:
    g = body.add_geom(name=name, contype=0, conaffinity=0, group=2, material=material, **kw)
    g.density = 0.0


def _add_torch(spec: mujoco.MjSpec, cell: ZhangCellSpec, face: float) -> None:
    """MIG torch on r1's flange: mount, body, bent neck, nozzle; 3.5 kg (assumed)."""
    flange = spec.site("r1/flange")
    body = flange.parent.add_body(name="torch", pos=flange.pos, quat=flange.quat)
    body.gravcomp = 1.0  # payload known to the controller
    T = cell.T_E1_T1
    tip, axis = T[:3, 3], T[:3, 2]
    s = cell.nozzle_standoff
    copper = _material(spec, "torch/copper", (0.80, 0.50, 0.25, 1))
    black = _material(spec, "torch/black", (0.08, 0.08, 0.09, 1))
    brass = _material(spec, "torch/brass", (0.75, 0.65, 0.35, 1))
    mount_top = np.array([0.0, 0.0, face + 0.045])
    nozzle_back = tip - axis * (s + 0.07)  # 70 mm nozzle
    bend = nozzle_back - axis * 0.06      # 60 mm swan neck before the nozzle
    _geoms(body, "torch/mount", black, mass=1.0, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
           fromto=[0, 0, face, *mount_top], size=[0.035, 0, 0])
    _geoms(body, "torch/body", black, mass=1.5, type=mujoco.mjtGeom.mjGEOM_CAPSULE,
           fromto=[*mount_top, *bend], size=[0.022, 0, 0])
    _geoms(body, "torch/neck", black, mass=0.6, type=mujoco.mjtGeom.mjGEOM_CAPSULE,
           fromto=[*bend, *nozzle_back], size=[0.015, 0, 0])
    # collision nozzle ends nozzle_standoff + TORCH_CLEARANCE before the wire tip
    body.add_geom(name="torch/nozzle", contype=1, conaffinity=1, group=3,
                  type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.011, 0, 0],
                  fromto=[*nozzle_back, *(tip - axis * (s + TORCH_CLEARANCE))]).mass = 0.4
    _visual(body, "torch/nozzle_visual", brass, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.011, 0, 0], fromto=[*nozzle_back, *(tip - axis * s)])
    if s > 1e-4:
        # the contact tip sticks out of the nozzle mouth: flush with it, its front disc would
        # z-fight (flicker) with the nozzle's front cap, drawn in the same plane
        proud = min(CONTACT_TIP_PROUD, s / 2)
        _visual(body, "torch/contact_tip_visual", copper, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[0.004, 0, 0],
                fromto=[*(tip - axis * (s + 0.01)), *(tip - axis * (s - proud))])
        _visual(body, "torch/wire_visual", copper, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[0.0006, 0, 0], fromto=[*(tip - axis * s), *tip])
    body.add_site(name="torch_tip", pos=tip, quat=_quat(T[:3, :3]), size=[0.004, 0, 0],
                  rgba=[1, 0.2, 0.2, 1], group=4)


def _add_gripper(spec: mujoco.MjSpec, cell: ZhangCellSpec, face: float) -> None:
    """Two-jaw pipe gripper on r2's flange, jaws closing along T2 x around T2's origin; 10 kg.

    The palm spans the jaws 5 mm short of the part; when the tool is long enough, it is a plate
    on a stem of the flange's diameter (so a wide palm does not sweep the forearm)."""
    flange = spec.site("r2/flange")
    body = flange.parent.add_body(name="gripper", pos=flange.pos, quat=flange.quat)
    body.gravcomp = 1.0
    grey = _material(spec, "gripper/grey", (0.55, 0.57, 0.60, 1))
    T = cell.T_E2_T2
    r, palm = cell.grip()
    jaw_t = 0.015
    # palm from the flange face up to 5 mm short of the pipe held at T2 (at least 10 mm thick)
    palm_top = max(face + 0.01, T[2, 3] - palm - 0.005)
    plate = GRIPPER_PLATE
    if palm_top - face <= plate + 0.01:     # a flat palm right on the flange (the bent pipe's)
        _geoms(body, "gripper/palm", grey, mass=6.0, type=mujoco.mjtGeom.mjGEOM_BOX,
               pos=[0, 0, (face + palm_top) / 2],
               size=[r + 2 * jaw_t, 0.05, (palm_top - face) / 2])
    else:   # a longer tool: a stem of the flange's size carries the palm plate
        _geoms(body, "gripper/stem", grey, mass=2.0, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
               fromto=[0, 0, face, 0, 0, palm_top - plate], size=[0.05, 0, 0])
        _geoms(body, "gripper/palm", grey, mass=4.0, type=mujoco.mjtGeom.mjGEOM_BOX,
               pos=[0, 0, palm_top - plate / 2], size=[r + 2 * jaw_t, 0.05, plate / 2])
    Rq = _quat(T[:3, :3])
    z0 = palm_top - T[2, 3]  # palm top in T2 (for T2 parallel to the flange)
    z1 = max(0.4 * r, 0.03)  # jaws reach past the pipe's centre line (30 mm onto a plate)
    for side, name in ((1, "gripper/jaw_a"), (-1, "gripper/jaw_b")):
        centre = T[:3, :3] @ np.array([side * (r + jaw_t / 2), 0, (z0 + z1) / 2]) + T[:3, 3]
        _geoms(body, name, grey, mass=2.0, type=mujoco.mjtGeom.mjGEOM_BOX, pos=centre, quat=Rq,
               size=[jaw_t / 2, 0.04, (z1 - z0) / 2])
    body.add_site(name="grip", pos=T[:3, 3], quat=Rq, size=[0.004, 0, 0], rgba=[0.2, 0.2, 1, 1],
                  group=4)


def _add_pipe(spec: mujoco.MjSpec, cell: ZhangCellSpec) -> None:
    """The bent pipe, rigidly held at T_E2_T2 @ T_T2_u in the gripper (flange) frame."""
    import trimesh

    pipe = cell.pipe
    T = cell.T_E2_T2 @ cell.T_T2_u
    body = spec.body("gripper").add_body(name="pipe", pos=T[:3, 3], quat=_quat(T[:3, :3]))
    body.gravcomp = 1.0
    steel = _material(spec, "pipe/steel", (0.62, 0.64, 0.68, 1), specular=0.6, shininess=0.6)
    if cell.parts:
        _add_mesh_parts(spec, cell, body, steel)
        return
    bead = _material(spec, "pipe/bead", (0.25, 0.22, 0.20, 1))
    shells = []
    for piece in pipe.pieces():
        for kind, v, f in (("solid", piece.solid_vertices, piece.solid_faces),
                           ("shell", piece.shell_vertices, piece.shell_faces)):
            spec.add_mesh(name=f"{piece.name}_{kind}", uservert=v.ravel().tolist(),
                          userface=f.ravel().tolist())
        col = body.add_geom(name=piece.name, type=mujoco.mjtGeom.mjGEOM_MESH, contype=1,
                            conaffinity=1, group=3, meshname=f"{piece.name}_solid")
        col.density = 0.0
        _visual(body, f"{piece.name}_visual", steel, type=mujoco.mjtGeom.mjGEOM_MESH,
                meshname=f"{piece.name}_shell")
        shells.append(trimesh.Trimesh(piece.shell_vertices, piece.shell_faces, process=False))
    for name, v, f in pipe.seam_beads():
        spec.add_mesh(name=name, uservert=v.ravel().tolist(), userface=f.ravel().tolist())
        _visual(body, name, bead, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name)
    # mass properties of the steel wall (the collision pieces are solid, the pipe is not)
    wall = trimesh.util.concatenate(shells)
    wall.density = pipe.density
    I = wall.moment_inertia
    body.explicitinertial = True
    body.mass = float(wall.mass)
    body.ipos = wall.center_mass
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    body.add_site(name="work_frame", size=[0.006, 0, 0], rgba=[0.2, 1, 0.2, 1], group=4)


def _add_mesh_parts(spec: mujoco.MjSpec, cell: ZhangCellSpec, body: mujoco.MjsBody,
                    material: str) -> None:
    """The mesh workpiece in the pipe body: visual + convex collision geoms per part, the steel
    union's mass properties as the body's inertial."""
    from ...sim.mesh_workpiece import add_mesh_workpiece

    for name, mesh in cell.parts:
        added = add_mesh_workpiece(spec, body, mesh, name, material=material,
                                   density=STEEL_DENSITY)
        for g in added.collision_geoms:
            spec.geom(g).density = 0.0      # the body's inertial is set below
    mass, com, I = part_mass_properties([m for _, m in cell.parts], cell.part_wall)
    body.explicitinertial = True
    body.mass = mass
    body.ipos = com
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    body.add_site(name="work_frame", size=[0.006, 0, 0], rgba=[0.2, 1, 0.2, 1], group=4)


def part_mass_properties(meshes, wall: float | None, density: float = STEEL_DENSITY
                         ) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (kg), centre of mass (3,) and inertia about it (3, 3) of the parts' union: solid, or
    a sheet ``wall`` m thick over the union's surface (thin-shell integrals over its triangles).
    The union comes from trimesh's manifold engine; if that fails, the parts are summed (their
    overlap counted twice)."""
    import trimesh

    if len(meshes) == 1:
        union = meshes[0]
    else:
        try:
            union = trimesh.boolean.union(list(meshes), engine="manifold")
        except Exception:  # noqa: BLE001  (no engine, or a non-manifold part)
            union = trimesh.util.concatenate(list(meshes))
    if wall is None:
        m = union.copy()
        m.density = density
        return float(m.mass), np.asarray(m.center_mass, dtype=float), \
            np.asarray(m.moment_inertia, dtype=float)
    tri = np.asarray(union.triangles, dtype=float)                     # (F, 3, 3)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    sigma = density * wall                                             # kg / m^2
    mass = sigma * float(area.sum())
    com = sigma * np.einsum("f,fj->j", area, tri.mean(axis=1)) / mass
    v = tri - com
    s = v.sum(axis=1)
    # integral of x x^T over a triangle: A / 12 (sum_i v_i v_i^T + s s^T)
    second = sigma * np.einsum("f,fij->ij", area / 12.0,
                               np.einsum("fki,fkj->fij", v, v) + np.einsum("fi,fj->fij", s, s))
    I = np.trace(second) * np.eye(3) - second
    return mass, com, I


def _add_world(spec: mujoco.MjSpec, cell: ZhangCellSpec) -> None:
    """Floor, sky, lights and the two cameras."""
    add_floor_and_sky(spec, cell.floor_z)
    world = spec.worldbody

    # the welding area: between the bases, on the side both robots reach towards
    p1, p2 = np.zeros(3), cell.T_R1_R2[:3, 3]
    mid = (p1 + p2) / 2
    reach = np.array([1.0, 0.0, 0.0]) + cell.T_R1_R2[:3, 0]
    side = np.array([-(p2 - p1)[1], (p2 - p1)[0], 0.0])
    side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else np.array([1, 0, 0.0])
    if side @ reach < 0:
        side = -side
    target = mid + 0.35 * side
    target[2] = -0.4  # the calibration height of Tables 2-3
    world.add_light(name="sun", pos=[*mid[:2], cell.floor_z + 5.0], dir=[0, 0, -1],
                    type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, castshadow=True,
                    diffuse=[0.6, 0.6, 0.6])
    lamp = target + 1.5 * side + np.array([0, 0, 1.9])
    world.add_light(name="weld_light", pos=lamp, dir=target - lamp,
                    type=mujoco.mjtLightType.mjLIGHT_SPOT, diffuse=[0.5, 0.5, 0.5])
    if cell.weld_view is not None:
        spot = np.asarray(cell.weld_view, dtype=float)
        a1, a2 = (float(np.arctan2(*(b - spot)[1::-1])) for b in (p1, p2))
        half = a1 + ((a2 - a1) % (2 * np.pi)) / 2
        gap = [min(abs((m - a + np.pi) % (2 * np.pi) - np.pi) for a in (a1, a2))
               for m in (half, half + np.pi)]
        az = half if gap[0] >= gap[1] else half + np.pi   # the middle of the wider free side
        e = np.deg2rad(35.0)
        eye = spot + 1.4 * np.array([np.cos(az) * np.cos(e), np.sin(az) * np.cos(e), np.sin(e)])
        world.add_camera(name="weld_cam", pos=eye, quat=_look_at(eye, spot), fovy=40.0)
    else:
        # level with the pipe, a little further out and narrower than a 40 deg view from
        # 0.4 m higher: the pedestals and the floor in front (a quarter of the frame) drop out
        eye = target + 1.85 * side + np.array([0, 0, 0.55])
        world.add_camera(name="weld_cam", pos=eye, quat=_look_at(eye, target),
                         mode=mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODYCOM, targetbody="pipe",
                         fovy=36.0)
    eye = mid + 4.5 * side + np.array([0, 0, 2.5])
    look = np.array([mid[0], mid[1], cell.floor_z + 1.0])
    world.add_camera(name="overview", pos=eye, quat=_look_at(eye, look), fovy=50.0)


# ----------------------------------------------------------------------------- pipe meshes
def _polar_dir(phi: float) -> np.ndarray:
    return np.array([np.cos(phi), np.sin(phi), 0.0])


def _tangent(phi: float) -> np.ndarray:
    return np.array([-np.sin(phi), np.cos(phi), 0.0])


def _rings(centre: np.ndarray, axis: np.ndarray, radial: np.ndarray, radius: float,
           planes: tuple[tuple[np.ndarray, float], tuple[np.ndarray, float]]) -> np.ndarray:
    """Points (2, N, 3) where the cylinder's lines cross the two planes n . x = h."""
    psi = np.linspace(0.0, 2 * np.pi, PIPE_SEGMENTS, endpoint=False)
    e = np.cos(psi)[:, None] * radial + np.sin(psi)[:, None] * np.array([0.0, 0.0, 1.0])
    base = centre + radius * e                                           # (N, 3)
    out = []
    for n, h in planes:
        s = (h - base @ n) / (axis @ n)
        out.append(base + s[:, None] * axis)
    return np.stack(out)


def _outward(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Faces flipped if the closed surface's signed volume is negative."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
    return f if vol > 0 else f[:, ::-1].copy()


def _solid_faces(N: int) -> np.ndarray:
    """Closed cut cylinder: ring A = 0..N-1, ring B = N..2N-1."""
    i = np.arange(N)
    j = (i + 1) % N
    side = np.concatenate([np.stack([i, j, N + j], 1), np.stack([i, N + j, N + i], 1)])
    k = np.arange(1, N - 1)
    cap_a = np.stack([np.zeros_like(k), k + 1, k], 1)
    cap_b = np.stack([np.full_like(k, N), N + k, N + k + 1], 1)
    return np.concatenate([side, cap_a, cap_b])


def _shell_faces(N: int) -> np.ndarray:
    """Closed hollow section: outer A, outer B, inner A, inner B rings of N vertices each."""
    i = np.arange(N)
    j = (i + 1) % N
    OA, OB, IA, IB = i, N + i, 2 * N + i, 3 * N + i
    OAj, OBj, IAj, IBj = j, N + j, 2 * N + j, 3 * N + j

    def quad(a, b, c, d):
        return np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])

    return np.concatenate([quad(OA, OAj, OBj, OB), quad(IAj, IA, IB, IBj),
                           quad(OAj, OA, IA, IAj), quad(OB, OBj, IBj, IB)])


def _pipe_pieces(pipe: BentPipe) -> list[PipePiece]:
    R, r, L = pipe.bend_radius, pipe.diameter / 2, pipe.straight_length
    bounds = pipe.section_bounds()
    specs = []  # (name, axis angle, plane A, plane B): planes (normal, offset)
    if L > 0:
        t0 = _tangent(0.0)
        specs.append(("pipe/ext_start", 0.0, (t0, -L), (t0, 0.0)))
    n = len(bounds) - 1
    for k in range(n):
        phi = 0.0 if k == 0 else np.pi / 2 if k == n - 1 else (bounds[k] + bounds[k + 1]) / 2
        specs.append((f"pipe/section{k + 1}", phi, (_tangent(bounds[k]), 0.0),
                      (_tangent(bounds[k + 1]), 0.0)))
    if L > 0:
        t1 = _tangent(np.pi / 2)
        specs.append(("pipe/ext_end", np.pi / 2, (t1, 0.0), (t1, L)))
    pieces = []
    for name, phi, pa, pb in specs:
        c, t, e1 = R * _polar_dir(phi), _tangent(phi), _polar_dir(phi)
        outer = _rings(c, t, e1, r, (pa, pb))
        inner = _rings(c, t, e1, r - pipe.wall, (pa, pb))
        sv = outer.reshape(-1, 3)
        hv = np.concatenate([outer.reshape(-1, 3), inner.reshape(-1, 3)])
        pieces.append(PipePiece(name, sv, _outward(sv, _solid_faces(PIPE_SEGMENTS)),
                                hv, _outward(hv, _shell_faces(PIPE_SEGMENTS))))
    return pieces


def _seam_beads(pipe: BentPipe, width: float = 0.006, height: float = 0.0015
                ) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """A dark band around each mitre's oval, ``width`` wide, ``height`` proud of the surface."""
    R, r = pipe.bend_radius, pipe.diameter / 2
    alpha = pipe.half_angle
    out = []
    for k, m in enumerate(pipe.mitre_angles, start=1):
        phi = m - alpha  # axis of the section before the mitre
        c, t, e1 = R * _polar_dir(phi), _tangent(phi), _polar_dir(phi)
        n = _tangent(m)
        oval = _rings(c, t, e1, r, ((n, 0.0), (n, 0.0)))[0]              # (N, 3) on the plane
        centre = R / np.cos(alpha) * _polar_dir(m)
        v = oval - centre
        unit = v / np.linalg.norm(v, axis=1, keepdims=True)
        rings = [oval + unit * height + n * width / 2, oval + unit * height - n * width / 2,
                 oval - unit * 0.003 - n * width / 2, oval - unit * 0.003 + n * width / 2]
        verts = np.concatenate(rings)
        N = PIPE_SEGMENTS
        i = np.arange(N)
        j = (i + 1) % N
        faces = []
        for a in range(4):
            b = (a + 1) % 4
            A, B = a * N, b * N
            faces += [np.stack([A + i, A + j, B + j], 1), np.stack([A + i, B + j, B + i], 1)]
        f = np.concatenate(faces)
        out.append((f"pipe/seam{k}_bead", verts, _outward(verts, f)))
    return out
