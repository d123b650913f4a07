"""Paper 2's cell (My et al.): the FD-V8 arm with its torch and a rotary positioner carrying a
cylindrical workpiece, assembled with ``mujoco.MjSpec`` from the generated models.

Frames (metres, radians): the MuJoCo world frame is the robot base frame B (on the floor, on
the J1 axis). The positioner's DH frame P0 sits at ``fdv8.positioner_base_pose()``; the table
frame W (site ``work_frame``: x along the positioner axis, origin on the axis at the table face)
turns with the table. The workpiece is a tube on the table, its axis = x_W, from x_W = 0 to
``length``.

Names, which other modules read: joints ``fdv8/joint1``..``fdv8/joint6``,
``positioner/joint1``; actuators ``fdv8/act1``.., ``positioner/act1``; sites ``torch_tip``,
``work_frame``, ``fdv8/flange``; bodies ``fdv8/base``, ``fdv8/link1``.., ``torch``,
``positioner/base``, ``positioner/table``, ``workpiece``; cameras ``weld_cam``, ``overview``.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ... import resources
from ...errors import InputError
from ...robots import fdv8
from ...sim.environment import add_floor_and_sky, look_at, quat, set_clearance_gap
from ...sim.simulate import add_penetration_sensor

#: the generated models, bundled files under models/ (see resources.model_file)
ARM_MODEL = "fdv8/fdv8.xml"
POSITIONER_MODEL = "rotary_positioner/rotary_positioner.xml"
TILT_ROTATE_MODEL = "tilt_rotate_positioner/tilt_rotate_positioner.xml"
#: clearance reporting distance (m), as in the bent-pipe cell (see cells/zhang2012/model.py)
CLEARANCE_MARGIN = 0.05
STEEL_DENSITY = 7850.0  # kg/m^3
JOINT_NAMES = [f"fdv8/joint{i}" for i in range(1, 7)] + ["positioner/joint1"]


def joint_names(positioner: str = "rotary_1axis") -> list[str]:
    """Joint names of the cell, robot first: ``fdv8/joint1..6, positioner/joint1[, joint2]``."""
    n = 2 if positioner == "tilt_rotate_2axis" else 1
    return JOINT_NAMES[:6] + [f"positioner/joint{i}" for i in range(1, n + 1)]


@dataclass(frozen=True)
class TubeWorkpiece:
    """A steel tube on the table, its axis along x_W from x_W = 0 to ``length`` (m)."""

    radius: float = 0.3
    length: float = 0.2
    wall: float = 0.01

    def __post_init__(self) -> None:
        if not (self.radius > 0 and self.length > 0 and 0 < self.wall < self.radius):
            raise InputError(f"workpiece tube needs radius > 0, length > 0 and 0 < wall < "
                             f"radius (m), got {self}")

    @property
    def mass(self) -> float:
        """kg, of the steel wall."""
        r, ri = self.radius, self.radius - self.wall
        return STEEL_DENSITY * np.pi * (r * r - ri * ri) * self.length


@dataclass(frozen=True)
class MeshParts:
    """A workpiece of mesh parts (trimesh), vertices already in the table frame W (m)."""

    parts: tuple = ()
    names: tuple[str, ...] = ()


@dataclass(frozen=True)
class PositionerCellSpec:
    """Parameters of the cell model: the positioner ("rotary_1axis" or "tilt_rotate_2axis"),
    the workpiece, the simulation timestep (s)."""

    workpiece: TubeWorkpiece | MeshParts = TubeWorkpiece()
    timestep: float = 0.002
    positioner: str = "rotary_1axis"


def _rename(spec: mujoco.MjSpec, kind: str, old: str, new: str) -> None:
    getattr(spec, kind)(old).name = new
    if kind == "body":  # contact excludes refer to bodies by name
        for ex in spec.excludes:
            ex.bodyname1 = new if ex.bodyname1 == old else ex.bodyname1
            ex.bodyname2 = new if ex.bodyname2 == old else ex.bodyname2


def _workpiece_body(spec: mujoco.MjSpec) -> mujoco.MjsBody:
    site = spec.site("work_frame")
    body = spec.body("positioner/table").add_body(name="workpiece", pos=site.pos,
                                                   quat=site.quat)
    body.gravcomp = 1.0
    return body


def _add_mesh_parts(spec: mujoco.MjSpec, wp: MeshParts) -> None:
    from ...sim.mesh_workpiece import add_mesh_workpiece

    body = _workpiece_body(spec)
    for k, mesh in enumerate(wp.parts):
        name = wp.names[k] if k < len(wp.names) else f"part{k + 1}"
        add_mesh_workpiece(spec, body, mesh, f"workpiece_{name}")


def _add_workpiece(spec: mujoco.MjSpec, wp: TubeWorkpiece) -> None:
    body = _workpiece_body(spec)
    r, ri, L = wp.radius, wp.radius - wp.wall, wp.length
    # tube inertia about its own axis (x_W) and across it, centre at x = L / 2
    m = wp.mass
    I_ax = 0.5 * m * (r * r + ri * ri)
    I_tr = m * (3 * (r * r + ri * ri) + L * L) / 12
    body.explicitinertial = True
    body.mass = m
    body.ipos = [L / 2, 0, 0]
    body.inertia = [I_ax, I_tr, I_tr]
    spec.add_material(name="workpiece/steel", rgba=[0.62, 0.64, 0.68, 1], specular=0.6,
                      shininess=0.6)
    spec.add_material(name="workpiece/mark", rgba=[0.2, 0.2, 0.22, 1])
    kw = dict(type=mujoco.mjtGeom.mjGEOM_CYLINDER, fromto=[0, 0, 0, L, 0, 0], size=[r, 0, 0])
    col = body.add_geom(name="workpiece/tube", contype=1, conaffinity=1, group=3, **kw)
    col.density = 0.0
    vis = body.add_geom(name="workpiece/tube_visual", contype=0, conaffinity=0, group=2,
                        material="workpiece/steel", **kw)
    vis.density = 0.0
    # a dark stripe along the side (y_W = -r), to see the table turn in the video; it stops
    # 1 mm short of the tube's ends: flush with them, its end faces would z-fight (flicker) with
    # the tube's end caps, drawn in the same planes
    mark = body.add_geom(name="workpiece/mark_visual", contype=0, conaffinity=0, group=2,
                         material="workpiece/mark", type=mujoco.mjtGeom.mjGEOM_BOX,
                         pos=[L / 2, -r, 0], size=[L / 2 - 0.001, 0.0015, 0.01])
    mark.density = 0.0


def _add_lights_cameras(spec: mujoco.MjSpec, cell: PositionerCellSpec) -> None:
    wp = cell.workpiece
    if isinstance(wp, TubeWorkpiece):
        T_B_W = fdv8.make_positioner().chain.fk(np.zeros(1))
        top = T_B_W[:3, 3] + T_B_W[:3, 0] * wp.length / 2 + np.array([0, 0, wp.radius])
    else:  # the parts' top centre at home (tilt 0)
        T_B_W = fdv8.make_tilt_rotate_positioner().chain.fk(np.zeros(2)) \
            if cell.positioner == "tilt_rotate_2axis" else fdv8.make_positioner().chain.fk(
                np.zeros(1))
        pts = np.concatenate([np.asarray(m.vertices) for m in wp.parts]) if wp.parts else \
            np.zeros((1, 3))
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        top = T_B_W[:3, :3] @ np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2,
                                        0.5 * (lo[2] + hi[2])]) + T_B_W[:3, 3]
    world = spec.worldbody
    world.add_light(name="sun", pos=[0.8, 0, 5.0], dir=[0, 0, -1],
                    type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, castshadow=True,
                    diffuse=[0.6, 0.6, 0.6])
    lamp = top + np.array([0.3, -1.5, 1.5])
    world.add_light(name="weld_light", pos=lamp, dir=top - lamp,
                    type=mujoco.mjtLightType.mjLIGHT_SPOT, diffuse=[0.5, 0.5, 0.5])
    # in front of the seam, level with the torch: the table turning under a still torch
    eye = top + np.array([-0.35, -1.0, 0.35])
    target = top + np.array([-0.1, 0.0, 0.05])
    world.add_camera(name="weld_cam", pos=eye, quat=look_at(eye, target), fovy=45.0)
    look = np.array([0.7, 0.0, 0.6])
    eye = look + np.array([0.9, -2.1, 0.9])
    world.add_camera(name="overview", pos=eye, quat=look_at(eye, look), fovy=45.0)


def build_spec(cell: PositionerCellSpec = PositionerCellSpec(),
               arm: mujoco.MjSpec | None = None,
               torch_tool: np.ndarray | None = None) -> mujoco.MjSpec:
    """The cell as an editable ``MjSpec``: the FD-V8 with its torch, or ``arm`` (a 6-axis
    arm's single-arm spec, e.g. ``RobotSource.mjcf()``: bodies base, link1..6, site flange)
    with a torch whose tip is at ``torch_tool`` (4, 4) in the flange frame. The arm is
    attached with the FD-V8's prefix ``fdv8/`` (the cell's robot slot: joint, actuator and
    geom-group names stay those of the cell)."""
    positioner_mjcf, tilt_rotate_mjcf = (
        resources.model_file(rel) for rel in (POSITIONER_MODEL, TILT_ROTATE_MODEL))
    spec = mujoco.MjSpec()
    spec.modelname = "my2019_positioner_cell"
    spec.compiler.degree = False
    spec.option.timestep = cell.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, -9.81]
    add_floor_and_sky(spec, 0.0)

    if arm is None:
        arm = mujoco.MjSpec.from_file(str(resources.model_file(ARM_MODEL)))
        built_in_torch = True
    else:
        if torch_tool is None:
            raise InputError("an arm robot in the positioner cell needs its torch tool")
        built_in_torch = False
    spec.attach(arm, prefix="fdv8/", frame=spec.worldbody.add_frame())
    if not built_in_torch:
        spec.delete(spec.key("fdv8/home"))
        _add_flange_torch(spec, "fdv8/", torch_tool)
    if cell.positioner == "tilt_rotate_2axis":
        T0, path = fdv8.tilt_rotate_base_pose(), tilt_rotate_mjcf
    elif cell.positioner == "rotary_1axis":
        T0, path = fdv8.positioner_base_pose(), positioner_mjcf
    else:
        raise InputError(f"unknown positioner {cell.positioner!r}; available: "
                         f"{', '.join(fdv8.POSITIONERS)}")
    spec.attach(mujoco.MjSpec.from_file(str(path)), prefix="positioner/",
                frame=spec.worldbody.add_frame(pos=T0[:3, 3], quat=quat(T0[:3, :3])))
    # the cell contract's names (shared with the bent-pipe cell)
    if built_in_torch:
        _rename(spec, "body", "fdv8/torch", "torch")
        _rename(spec, "site", "fdv8/torch_tip", "torch_tip")
    _rename(spec, "site", "positioner/work_frame", "work_frame")
    if isinstance(cell.workpiece, MeshParts):
        _add_mesh_parts(spec, cell.workpiece)
    else:
        _add_workpiece(spec, cell.workpiece)
    _add_lights_cameras(spec, cell)
    for a, b in (("world", "fdv8/base"), ("world", "positioner/base"),
                 ("positioner/table", "workpiece")):
        spec.add_exclude(bodyname1=a, bodyname2=b)
    set_clearance_gap(spec, CLEARANCE_MARGIN)
    add_penetration_sensor(spec)
    n = len(joint_names(cell.positioner))
    if not built_in_torch:  # a converted arm's servos, sized with the torch it carries
        from ...robots.urdf_mjcf import retune_servos

        retune_servos(spec, "fdv8/", np.zeros(n))
    spec.add_key(name="home", qpos=np.zeros(n), ctrl=np.zeros(n))
    return spec


#: the torch on an arm robot's flange (assumed, as the two-robot cell's): mount, body, nozzle
TORCH_MASS_KG = 3.0
#: the collision nozzle ends this far (m) before the wire tip (the arc's stick-out)
TORCH_STICKOUT = 0.015


def _add_flange_torch(spec: mujoco.MjSpec, prefix: str, T: np.ndarray) -> None:
    """A MIG torch on the arm's flange: body ``torch`` (geoms ``torch/...``) and site
    ``torch_tip`` at ``T`` (the tip in the flange frame, z = the torch axis into the work)."""
    flange = spec.site(f"{prefix}flange")
    parent = flange.parent
    body = parent.add_body(name="torch", pos=flange.pos, quat=flange.quat)
    body.gravcomp = 1.0
    tip, axis = np.asarray(T[:3, 3], dtype=float), np.asarray(T[:3, 2], dtype=float)
    nozzle_back = tip - axis * (TORCH_STICKOUT + 0.07)
    bend = nozzle_back - axis * 0.06
    mount_top = np.array([0.0, 0.0, 0.045])
    spec.add_material(name="torch/black", rgba=[0.08, 0.08, 0.09, 1])
    spec.add_material(name="torch/brass", rgba=[0.75, 0.65, 0.35, 1])
    pieces = (("torch/mount", mujoco.mjtGeom.mjGEOM_CYLINDER, [0, 0, 0, *mount_top], 0.035,
               0.35, "torch/black"),
              ("torch/body", mujoco.mjtGeom.mjGEOM_CAPSULE, [*mount_top, *bend], 0.022, 0.4,
               "torch/black"),
              ("torch/neck", mujoco.mjtGeom.mjGEOM_CAPSULE, [*bend, *nozzle_back], 0.015, 0.15,
               "torch/black"),
              ("torch/nozzle", mujoco.mjtGeom.mjGEOM_CYLINDER,
               [*nozzle_back, *(tip - axis * TORCH_STICKOUT)], 0.011, 0.1, "torch/brass"))
    for name, kind, fromto, r, share, mat in pieces:
        col = body.add_geom(name=name, type=kind, fromto=fromto, size=[r, 0, 0], contype=1,
                            conaffinity=1, group=3)
        col.mass = TORCH_MASS_KG * share
        vis = body.add_geom(name=f"{name}_visual", type=kind, fromto=fromto, size=[r, 0, 0],
                            contype=0, conaffinity=0, group=2, material=mat)
        vis.density = 0.0
    body.add_site(name="torch_tip", pos=tip, quat=quat(T[:3, :3]), size=[0.004, 0, 0],
                  rgba=[1, 0.3, 0, 1])
    for b in {parent.name, f"{prefix}link6", f"{prefix}link5"}:
        if spec.body(b) is not None:
            spec.add_exclude(bodyname1=b, bodyname2="torch")


def build_model(cell: PositionerCellSpec = PositionerCellSpec()) -> mujoco.MjModel:
    """The compiled cell model."""
    return build_spec(cell).compile()
