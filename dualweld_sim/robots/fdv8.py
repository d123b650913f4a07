"""The FD-V8 welding robot with a one-axis rotary positioner (My, Tung, Bien & Le), standard DH.

Frames (all right-handed, metres, radians):

* ``B`` -- the robot base frame, also the cell's world frame: origin on the floor on the J1 axis,
  z up, x the direction the arm points at q = 0.
* DH frames 1..6 of the robot (standard DH, eq. (1) of the paper); frame 6 is the **torch frame**:
  origin at the torch tip (TCP), z along the torch axis, pointing out of the nozzle into the work.
* ``P0`` -- the positioner's DH base frame, z along the positioner axis; ``P1`` its DH frame 1.
* ``W`` -- the positioner table frame ``work_frame`` that carries the workpiece and the seam:
  x along the positioner axis, origin on the axis at the table face; it turns with the table.

How Table I was read (the extraction is garbled; lengths are kept exactly as printed):

====  =========  =========  ==========  =======  ===============================================
row   theta_i    d_i (m)    a_i (m)     alpha_i  reading
====  =========  =========  ==========  =======  ===============================================
1     q1         d1 = 0.45  a1 = 0.16   -pi/2    d1 is not given in the text: **assumed** 0.45
2     q2 - pi/2  0          a2 = 0.615  0        offset -pi/2: upper arm vertical at q2 = 0
3     q3         0          a3 = 0.125  -pi/2
4     q4         d4 = 0.65  0           +pi/2    the table prints "d1" here; the text lists d4
5     q5         0          a5 = 0      -pi/2    spherical wrist (axes 4, 5, 6 meet)
6     q6         d6 = 0.475 0           -pi/4    torch: TCP on the J6 axis 0.475 m from the wrist
                                                 centre, torch axis bent 45 deg off the J6 axis
E     q7         d7 = 0.45  0 (a7)      --       the positioner, its own one-joint chain (below)
====  =========  =========  ==========  =======  ===============================================

* Row 6's alpha = -pi/4 is read as the bend of a 45-degree torch neck whose TCP lies on the J6
  axis (the common design: turning J6 leaves the TCP in place). The usual industrial wrist has
  alpha6 = 0; ``make_fdv8(torch_tilt=0.0)`` gives the straight-torch variant.
* Row E (q7, d7, a7, -pi/2) is the positioner. It is modelled as its own chain: one revolute
  joint whose axis is horizontal, along world -x, 1.54 m in front of the robot at a height of
  0.40 m (**assumed**: the paper gives no placement). d7 = 0.45 m is read as the offset along the
  axis from the positioner's headstock frame P0 to the table face (origin of W); a7 is unknown
  and set to 0. The table faces the robot, so the helix of eq. (14) (x_W = 0.01..0.17 m) lies
  between the table and the robot, its top at about (1.0, 0, 0.7) m in B.
* Joint order of the unified 7-vector: ``q = [J1..J6, P]`` -- the six robot joints first, the
  positioner last (Table I's q7). The paper's text puts the positioner first; we follow the table.

Joint ranges and speeds: the FD-V8 ranges of J1..J3 are those quoted for the OTC Daihen FD-V8
(J1 +-170, J2 -155..+90, J3 -170..+190 deg); the wrist ranges and all speeds are **assumptions**
of the order of published figures for 6-8 kg arc-welding arms, not read from a datasheet (none is
available to us), mapped onto our DH sign conventions (q2 > 0 leans the upper arm forward,
q3 > 0 lowers the forearm, q5 > 0 bends the flange down at the home pose).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np

from ..errors import InputError
from ..kinematics.dh import DHChain, DHConvention, DHRow
from .arm import JointLimits

# ---------------------------------------------------------------------------------------------
# Table I numbers (metres, radians). Module-level so the MJCF generator can use them.
# ---------------------------------------------------------------------------------------------
#: J2 axis height above the floor (base frame B). Not given in the paper: assumed.
D1 = 0.45
A1 = 0.16
A2 = 0.615
A3 = 0.125
D4 = 0.65
A5 = 0.0
#: wrist centre to torch tip (TCP), along the J6 axis
D6 = 0.475
#: positioner headstock frame P0 to the table face, along the positioner axis
D7 = 0.45
#: Table I row 6 alpha: the torch axis is bent this much (about x6) off the J6 axis
TORCH_TILT = -np.pi / 4
#: joint-2 zero offset: theta2 = q2 - pi/2 puts the upper arm vertical at q2 = 0
THETA2_OFFSET = -np.pi / 2
#: wrist centre to the tool-mounting flange along J6 (visual only, for the MJCF model): assumed
WRIST_TO_FLANGE = 0.10

#: origin of the positioner frame P0 in B (m): 1.54 m in front of J1, axis 0.40 m above the floor
POSITIONER_ORIGIN = np.array([1.54, 0.0, 0.40])
#: orientation of P0 in B: z0 (the axis) = -x_B (the table faces the robot), x0 = +z_B (up)
R_B_P0 = np.array([[0.0, 0.0, -1.0],
                   [0.0, 1.0, 0.0],
                   [1.0, 0.0, 0.0]])
#: orientation of W in P1: x_W = z_P1 (the axis), z_W = x_P1 (up at q7 = 0), y_W = -y_P1
R_P1_W = np.array([[0.0, 0.0, 1.0],
                   [0.0, -1.0, 0.0],
                   [1.0, 0.0, 0.0]])

ROBOT_JOINT_NAMES = ("J1", "J2", "J3", "J4", "J5", "J6")
POSITIONER_JOINT_NAMES = ("P1",)

# Tilt-rotate (two-axis) positioner, beyond the paper (assumed numbers of a 250-500 kg class
# welding positioner): P0 on the tilt axis, which runs along y_B; the turntable's axis is up at
# tilt 0 and its face TILT_TABLE_HEIGHT above the tilt axis; W = the table frame (z = the table
# normal, x in the table plane).
#: origin of the tilt-rotate positioner's frame P0 in B (m): the tilt axis' height and place
TILT_ROTATE_ORIGIN = np.array([1.15, 0.0, 0.75])
#: orientation of P0 in B: z0 = tilt axis = y_B, x0 = x_B, y0 = -z_B
R_B_P0_TILT = np.array([[1.0, 0.0, 0.0],
                        [0.0, 0.0, 1.0],
                        [0.0, -1.0, 0.0]])
#: table face above the tilt axis (m)
TILT_TABLE_HEIGHT = 0.10
TILT_ROTATE_JOINT_NAMES = ("tilt", "rotate")
#: tilt +-120 deg, rotate +-3 turns; 60 and 120 deg/s (assumed)
TILT_ROTATE_RANGES_DEG = ((-120.0, 120.0), (-1080.0, 1080.0))
TILT_ROTATE_SPEEDS_DEG_S = (60.0, 120.0)

#: robot ranges (deg), our DH sign conventions. J1-J3: FD-V8 figures; J4-J6: assumed.
ROBOT_RANGES_DEG = ((-170.0, 170.0), (-155.0, 90.0), (-170.0, 190.0),
                    (-170.0, 170.0), (-140.0, 140.0), (-205.0, 205.0))
#: robot maximum joint speeds (deg/s): assumed (order of 6-8 kg arc-welding arms)
ROBOT_SPEEDS_DEG_S = (210.0, 210.0, 220.0, 410.0, 410.0, 610.0)
#: positioner: an endless-turn table modelled as +-3 turns (cable limit), 150 deg/s: assumed
POSITIONER_RANGES_DEG = ((-1080.0, 1080.0),)
POSITIONER_SPEEDS_DEG_S = (150.0,)


class DHRowNumbers(NamedTuple):
    """One standard-DH row: T = Rz(q + theta_offset) Tz(d) Tx(a) Rx(alpha); m and rad."""

    name: str
    d: float
    a: float
    alpha: float
    theta_offset: float


def robot_dh_rows(torch_tilt: float = TORCH_TILT) -> tuple[DHRowNumbers, ...]:
    """The six standard-DH rows of the FD-V8 with its torch (row 6 ends at the torch tip)."""
    return (
        DHRowNumbers("J1", D1, A1, -np.pi / 2, 0.0),
        DHRowNumbers("J2", 0.0, A2, 0.0, THETA2_OFFSET),
        DHRowNumbers("J3", 0.0, A3, -np.pi / 2, 0.0),
        DHRowNumbers("J4", D4, 0.0, np.pi / 2, 0.0),
        DHRowNumbers("J5", 0.0, A5, -np.pi / 2, 0.0),
        DHRowNumbers("J6", D6, 0.0, float(torch_tilt), 0.0),
    )


def positioner_dh_rows() -> tuple[DHRowNumbers, ...]:
    """The positioner's single standard-DH row (P0 -> P1): the table face d7 along the axis."""
    return (DHRowNumbers("P1", D7, 0.0, 0.0, 0.0),)


def positioner_base_pose() -> np.ndarray:
    """T_B_P0 (4, 4): the positioner's DH base frame in the robot base frame (m)."""
    T = np.eye(4)
    T[:3, :3] = R_B_P0
    T[:3, 3] = POSITIONER_ORIGIN
    return T


def work_in_table_pose() -> np.ndarray:
    """T_P1_W (4, 4): the table frame W in the positioner's last DH frame (pure rotation)."""
    T = np.eye(4)
    T[:3, :3] = R_P1_W
    return T


def _chain(rows: tuple[DHRowNumbers, ...], T_base: np.ndarray | None = None,
           T_flange: np.ndarray | None = None) -> DHChain:
    dh = tuple(DHRow(alpha=r.alpha, a=r.a, d=r.d, theta_offset=r.theta_offset) for r in rows)
    return DHChain(rows=dh, convention=DHConvention.STANDARD,
                   T_base=np.eye(4) if T_base is None else T_base,
                   T_flange=np.eye(4) if T_flange is None else T_flange)


@dataclass(frozen=True)
class SerialModel:
    """A named serial chain with joint ranges (rad) and speed limits (rad/s)."""

    name: str
    chain: DHChain
    limits: JointLimits
    joint_names: tuple[str, ...]
    description: str = ""
    #: a 6-axis arm robot (robots.arm.Arm, UrdfArm, UrdfRobot) this model is made from, with
    #: its torch: ``chain.fk(q) == arm.fk(q) @ tool`` (see :func:`arm_model`); None for the
    #: FD-V8, whose torch is its DH row 6
    arm: object | None = field(default=None, compare=False)
    tool: np.ndarray | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        n = self.chain.n
        for field_name in ("lower", "upper", "max_speed"):
            v = getattr(self.limits, field_name)
            if np.shape(v) != (n,):
                raise InputError(f"{self.name}: limits.{field_name} must have shape ({n},), "
                                 f"got {np.shape(v)}")
        if len(self.joint_names) != n:
            raise InputError(f"{self.name}: {n} joints but {len(self.joint_names)} names")
        if np.any(self.limits.lower >= self.limits.upper):
            raise InputError(f"{self.name}: every lower limit must be below its upper limit")

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.chain.n

    @property
    def lower(self) -> np.ndarray:
        return self.limits.lower

    @property
    def upper(self) -> np.ndarray:
        return self.limits.upper

    @property
    def max_speed(self) -> np.ndarray:
        return self.limits.max_speed


def make_fdv8(torch_tilt: float = TORCH_TILT) -> SerialModel:
    """The FD-V8 arm with its torch: ``chain.fk(q)`` is the torch frame (TCP) in B."""
    return SerialModel(
        name="fdv8",
        chain=_chain(robot_dh_rows(torch_tilt)),
        limits=JointLimits.from_deg(list(ROBOT_RANGES_DEG), list(ROBOT_SPEEDS_DEG_S)),
        joint_names=ROBOT_JOINT_NAMES,
        description="OTC FD-V8 6R welding robot with a 45-deg torch (My et al., Table I, "
                    "standard DH); see dualweld_sim/robots/fdv8.py for the reading",
    )


def standard_chain(chain: DHChain, tool: np.ndarray | None = None) -> DHChain:
    """The same chain in the standard DH convention (signs and offsets kept), with ``tool``
    (4, 4) appended after its flange: ``standard_chain(c, X).fk(q) == c.fk(q) @ X``.

    Modified DH, T_base prod_i [Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)] T_flange,
    regrouped: T_base Rx(alpha_0) Tx(a_0) becomes the base, [Rz(theta_i) Tz(d_i)
    Tx(a_i) Rx(alpha_i)] standard row i (alpha_i, a_i from modified row i + 1), and the last row
    ends with Tz(d_6) (a = alpha = 0)."""
    tool = np.eye(4) if tool is None else np.asarray(tool, dtype=float)
    if chain.convention is DHConvention.STANDARD:
        return DHChain(rows=chain.rows, convention=DHConvention.STANDARD, T_base=chain.T_base,
                       T_flange=np.asarray(chain.T_flange) @ tool)
    r = chain.rows
    ca, sa = np.cos(r[0].alpha), np.sin(r[0].alpha)
    B0 = np.array([[1.0, 0.0, 0.0, r[0].a], [0.0, ca, -sa, 0.0], [0.0, sa, ca, 0.0],
                   [0.0, 0.0, 0.0, 1.0]])
    rows = tuple(DHRow(alpha=(r[i + 1].alpha if i + 1 < len(r) else 0.0),
                       a=(r[i + 1].a if i + 1 < len(r) else 0.0), d=r[i].d,
                       theta_offset=r[i].theta_offset, sign=r[i].sign) for i in range(len(r)))
    return DHChain(rows=rows, convention=DHConvention.STANDARD,
                   T_base=np.asarray(chain.T_base, dtype=float) @ B0,
                   T_flange=np.asarray(chain.T_flange, dtype=float) @ tool)


def arm_model(arm, tool: np.ndarray, name: str | None = None) -> SerialModel:
    """A 6-axis arm (an ``Arm``: its DH ``chain``, ``limits``, ``fk``) with a torch ``tool``
    (the torch tip frame in the arm's flange frame, z = the torch axis into the work) as the
    positioner cell's robot: its standard-DH chain ends at the torch tip. The chain must be
    the arm's FK (checked: 1e-9 m at 32 random in-range configurations)."""
    chain = standard_chain(arm.chain, tool)
    rng = np.random.default_rng(11)
    q = rng.uniform(arm.limits.lower, arm.limits.upper, size=(32, 6))
    err = float(np.abs(chain.fk(q) - arm.fk(q) @ tool).max())
    if err > 1e-9:
        raise InputError(f"robot {arm.name!r}: its DH chain misses its own FK by {err:.3g} m; "
                         "it cannot be the positioner cell's robot")
    return SerialModel(name=name or arm.name, chain=chain, limits=arm.limits,
                       joint_names=ROBOT_JOINT_NAMES,
                       description=getattr(arm, "description", "") or str(arm.name),
                       arm=arm, tool=np.asarray(tool, dtype=float))


def tilt_rotate_dh_rows() -> tuple[DHRowNumbers, ...]:
    """Standard-DH rows of the tilt-rotate positioner: tilt about z0 (then Rx(+pi/2) turns z
    up), rotate about z1 with the table face TILT_TABLE_HEIGHT along it."""
    return (DHRowNumbers("tilt", 0.0, 0.0, np.pi / 2, 0.0),
            DHRowNumbers("rotate", TILT_TABLE_HEIGHT, 0.0, 0.0, 0.0))


def tilt_rotate_base_pose() -> np.ndarray:
    """T_B_P0 (4, 4) of the tilt-rotate positioner (m)."""
    T = np.eye(4)
    T[:3, :3] = R_B_P0_TILT
    T[:3, 3] = TILT_ROTATE_ORIGIN
    return T


def make_tilt_rotate_positioner() -> SerialModel:
    """Two-axis tilt + rotate positioner: ``chain.fk(q)`` is the table frame W in B."""
    return SerialModel(
        name="tilt_rotate_2axis",
        chain=_chain(tilt_rotate_dh_rows(), tilt_rotate_base_pose()),
        limits=JointLimits.from_deg(list(TILT_ROTATE_RANGES_DEG),
                                    list(TILT_ROTATE_SPEEDS_DEG_S)),
        joint_names=TILT_ROTATE_JOINT_NAMES,
        description="two-axis tilt-rotate positioner, tilt axis along y_B (assumed placement)",
    )


def make_positioner() -> SerialModel:
    """The one-axis rotary positioner: ``chain.fk(q)`` is the table frame W in B."""
    return SerialModel(
        name="fdv8_positioner",
        chain=_chain(positioner_dh_rows(), positioner_base_pose(), work_in_table_pose()),
        limits=JointLimits.from_deg(list(POSITIONER_RANGES_DEG), list(POSITIONER_SPEEDS_DEG_S)),
        joint_names=POSITIONER_JOINT_NAMES,
        description="one-axis rotary positioner, horizontal axis along -x_B (assumed placement)",
    )


def _inv_T(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms (..., 4, 4)."""
    R = T[..., :3, :3]
    Rt = np.swapaxes(R, -1, -2)
    out = np.zeros_like(T)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


class _ChainConsts(NamedTuple):
    """A standard-DH chain's numbers as Python floats, for the single-pose kernels."""

    rows: tuple  # per row: (theta_offset, d, a, cos alpha, sin alpha, alpha != 0, sign)
    base: tuple  # T_base columns x, y, z, p (each a 3-tuple)
    flange: tuple | None  # T_flange's (R row-major 9-tuple, t 3-tuple), or None when identity


def _chain_consts(chain: DHChain) -> _ChainConsts:
    rows = tuple((float(r.theta_offset), float(r.d), float(r.a), float(np.cos(r.alpha)),
                  float(np.sin(r.alpha)), r.alpha != 0.0, float(r.sign)) for r in chain.rows)
    B = np.asarray(chain.T_base, dtype=float)
    base = tuple(tuple(B[:3, k].tolist()) for k in range(4))
    F = np.asarray(chain.T_flange, dtype=float)
    flange = None if np.array_equal(F, np.eye(4)) else (tuple(F[:3, :3].ravel().tolist()),
                                                          tuple(F[:3, 3].tolist()))
    return _ChainConsts(rows, base, flange)


def _walk(cc: _ChainConsts, qs, x, y, z, p, axes: list | None):
    """The standard-DH recurrence Rz(q + offset) Tz(d) Tx(a) Rx(alpha) on Python floats, from
    the frame with columns x, y, z, origin p (3-tuples, in any frame A); appends each joint's
    (axis, origin) in A to ``axes`` before its row (the axis in the direction of positive q:
    z times the joint's DH sign), returns the last DH frame's columns (T_flange not applied).
    The order of operations of ``DHChain._columns_one``."""
    x0, x1, x2 = x
    y0, y1, y2 = y
    z0, z1, z2 = z
    p0, p1, p2 = p
    cos, sin = math.cos, math.sin
    for (off, d, a, ca, sa, has_alpha, sg), qi in zip(cc.rows, qs):
        if axes is not None:
            if sg > 0.0:
                axes.append((z0, z1, z2, p0, p1, p2))
            else:
                axes.append((-z0, -z1, -z2, p0, p1, p2))
        if sg < 0.0:
            qi = -qi
        th = qi + off if off else qi
        c, s = cos(th), sin(th)
        x0, x1, x2, y0, y1, y2 = (c * x0 + s * y0, c * x1 + s * y1, c * x2 + s * y2,
                                  c * y0 - s * x0, c * y1 - s * x1, c * y2 - s * x2)
        if d != 0.0:
            p0, p1, p2 = p0 + d * z0, p1 + d * z1, p2 + d * z2
        if a != 0.0:
            p0, p1, p2 = p0 + a * x0, p1 + a * x1, p2 + a * x2
        if has_alpha:
            y0, y1, y2, z0, z1, z2 = (ca * y0 + sa * z0, ca * y1 + sa * z1, ca * y2 + sa * z2,
                                      ca * z0 - sa * y0, ca * z1 - sa * y1, ca * z2 - sa * y2)
    return (x0, x1, x2), (y0, y1, y2), (z0, z1, z2), (p0, p1, p2)


def _apply_flange(fl, x, y, z, p):
    """Columns of [x y z p] @ T_flange (fl from _chain_consts, not None)."""
    (r00, r01, r02, r10, r11, r12, r20, r21, r22), (t0, t1, t2) = fl
    cols = []
    for c0, c1, c2 in ((r00, r10, r20), (r01, r11, r21), (r02, r12, r22)):
        cols.append((x[0] * c0 + y[0] * c1 + z[0] * c2, x[1] * c0 + y[1] * c1 + z[1] * c2,
                     x[2] * c0 + y[2] * c1 + z[2] * c2))
    cols.append((x[0] * t0 + y[0] * t1 + z[0] * t2 + p[0],
                 x[1] * t0 + y[1] * t1 + z[1] * t2 + p[1],
                 x[2] * t0 + y[2] * t1 + z[2] * t2 + p[2]))
    return tuple(cols)


class CellPose(NamedTuple):
    """One configuration's kinematics on Python floats (see ``RedundantCell.pose_one``).

    ``R_W`` (x, y, z columns, 3-tuples) and ``p_W`` of the torch in W; ``W_B`` the table frame
    W in B as columns (x, y, z, origin); ``jac``: per joint, the relative Jacobian column
    (vx, vy, vz, wx, wy, wz) in W, or None when not asked for; ``pos_axes_B``: the positioner
    joint axes in B (3-tuples), with the Jacobian only.
    """

    R_W: tuple
    p_W: tuple
    W_B: tuple
    jac: list | None
    pos_axes_B: list | None


class ToolInWork(NamedTuple):
    """The torch relative to the table: pose T_W_tool (..., 4, 4) and Jacobian (..., 6, n) in W."""

    T: np.ndarray
    J: np.ndarray


@dataclass(frozen=True)
class RedundantCell:
    """Robot + positioner as one redundant system, ``q = [J1..J6, P...]`` (rad): 7 joints with
    the paper's one-axis table, 8 with a tilt-rotate positioner (n below).

    The task lives in the table frame W: the torch tip pose relative to the turning workpiece.
    """

    robot: SerialModel
    positioner: SerialModel

    def __post_init__(self) -> None:
        if self.positioner.n not in (1, 2):
            raise InputError(f"the positioner must have one or two joints, got "
                             f"{self.positioner.n}")
        for m in (self.robot, self.positioner):
            if m.chain.convention is not DHConvention.STANDARD:
                raise InputError(f"{m.name}: RedundantCell expects standard-DH chains, "
                                 f"got {m.chain.convention.value}")

    @property
    def n(self) -> int:
        """Number of joints of the unified chain (6 + the positioner's)."""
        return self.robot.n + self.positioner.n

    @property
    def n_robot(self) -> int:
        """Number of robot joints: the first entries of q."""
        return self.robot.n

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.robot.joint_names + self.positioner.joint_names

    @property
    def lower(self) -> np.ndarray:
        """Lower joint limits (n,), rad."""
        return np.concatenate([self.robot.lower, self.positioner.lower])

    @property
    def upper(self) -> np.ndarray:
        """Upper joint limits (n,), rad."""
        return np.concatenate([self.robot.upper, self.positioner.upper])

    @property
    def max_speed(self) -> np.ndarray:
        """Maximum joint speeds (n,), rad/s."""
        return np.concatenate([self.robot.max_speed, self.positioner.max_speed])

    @property
    def positioner_axis(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit direction (3,) of the (first) positioner axis in B and a point (3,) on it (m)."""
        T0 = self.positioner.chain.T_base
        return T0[:3, 2].copy(), T0[:3, 3].copy()

    def positioner_axes(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Directions (..., n_p, 3) of the positioner's joint axes in B and a point on each
        (..., n_p, 3), m, at joints q (..., n)."""
        q = self._check(q)
        chain = self.positioner.chain
        qp = q[..., self.robot.n:]
        if chain.n == 1:
            a, o = self.positioner_axis
            shape = qp.shape[:-1] + (1, 3)
            return np.broadcast_to(a, shape).copy(), np.broadcast_to(o, shape).copy()
        F = chain.frames(qp)  # (..., n_p, 4, 4); joint i turns about z of frame i-1
        base = np.broadcast_to(chain.T_base, F.shape[:-3] + (1, 4, 4))
        prev = np.concatenate([base, F[..., :-1, :, :]], axis=-3)
        return prev[..., :, :3, 2], prev[..., :, :3, 3]

    def _check(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape[-1] != self.n:
            raise InputError(f"expected joint vectors of length {self.n} ([J1..J6, P]), "
                             f"got shape {q.shape}")
        return q

    @cached_property
    def _consts(self) -> tuple[_ChainConsts, _ChainConsts]:
        """(robot, positioner) chain numbers for :meth:`pose_one` (computed once)."""
        return _chain_consts(self.robot.chain), _chain_consts(self.positioner.chain)

    def _work_one(self, qs: list) -> tuple:
        """T_B_W of one configuration (list of n floats) as columns (x, y, z, origin), and the
        positioner joint axes in B [(z, origin), ...] (6-tuples)."""
        pc = self._consts[1]
        pax: list = []
        cols = _walk(pc, qs[self.robot.n:], *pc.base, pax)
        if pc.flange is not None:
            cols = _apply_flange(pc.flange, *cols)
        return cols, pax

    def pose_one(self, q, jacobian: bool = True) -> CellPose:
        """The torch in W for one configuration q (n,) on Python floats -- the single-pose
        kernel behind ``tool_in_work``/``fk_tool_in_work``/``fk_work`` for one q (numpy's
        per-call cost dominates at one pose; the closed-loop IK calls this per iteration).

        The robot's DH recurrence starts from its base frame expressed in W, so every frame,
        and every Jacobian column, comes out in W directly.
        """
        qs = q.tolist() if isinstance(q, np.ndarray) else [float(v) for v in q]
        if len(qs) != self.n:
            self._check(np.asarray(qs))
        (xw, yw, zw, pw), pax = self._work_one(qs)
        xw0, xw1, xw2 = xw
        yw0, yw1, yw2 = yw
        zw0, zw1, zw2 = zw
        pw0, pw1, pw2 = pw

        def to_w(v0, v1, v2):
            return (xw0 * v0 + xw1 * v1 + xw2 * v2, yw0 * v0 + yw1 * v1 + yw2 * v2,
                    zw0 * v0 + zw1 * v1 + zw2 * v2)

        rc = self._consts[0]
        bx, by, bz, bp = rc.base
        rax: list | None = [] if jacobian else None
        x, y, z, p = _walk(rc, qs[:self.robot.n], to_w(*bx), to_w(*by), to_w(*bz),
                           to_w(bp[0] - pw0, bp[1] - pw1, bp[2] - pw2), rax)
        if rc.flange is not None:
            x, y, z, p = _apply_flange(rc.flange, x, y, z, p)
        if not jacobian:
            return CellPose(R_W=(x, y, z), p_W=p, W_B=(xw, yw, zw, pw), jac=None,
                            pos_axes_B=None)
        p0, p1, p2 = p
        jac = []
        for z0, z1, z2, o0, o1, o2 in rax:
            r0, r1, r2 = p0 - o0, p1 - o1, p2 - o2
            jac.append((z1 * r2 - z2 * r1, z2 * r0 - z0 * r2, z0 * r1 - z1 * r0, z0, z1, z2))
        axes_b = []
        for a0, a1, a2, o0, o1, o2 in pax:
            axes_b.append((a0, a1, a2))
            a0, a1, a2 = to_w(a0, a1, a2)
            o0, o1, o2 = to_w(o0 - pw0, o1 - pw1, o2 - pw2)
            r0, r1, r2 = p0 - o0, p1 - o1, p2 - o2
            jac.append((a2 * r1 - a1 * r2, a0 * r2 - a2 * r0, a1 * r0 - a0 * r1, -a0, -a1, -a2))
        return CellPose(R_W=(x, y, z), p_W=p, W_B=(xw, yw, zw, pw), jac=jac, pos_axes_B=axes_b)

    @staticmethod
    def _T_of(cols) -> np.ndarray:
        x, y, z, p = cols
        return np.array([[x[0], y[0], z[0], p[0]], [x[1], y[1], z[1], p[1]],
                         [x[2], y[2], z[2], p[2]], [0.0, 0.0, 0.0, 1.0]])

    def fk_work(self, q: np.ndarray) -> np.ndarray:
        """T_B_W: table frame in B for q (..., n) -> (..., 4, 4)."""
        q = self._check(q)
        if q.ndim == 1:
            return self._T_of(self._work_one(q.tolist())[0])
        return self.positioner.chain.fk(q[..., self.robot.n:])

    def fk_tool(self, q: np.ndarray) -> np.ndarray:
        """T_B_tool: torch frame in B for q (..., n) -> (..., 4, 4)."""
        q = self._check(q)
        return self.robot.chain.fk(q[..., :self.robot.n])

    def fk_tool_in_work(self, q: np.ndarray) -> np.ndarray:
        """T_W_tool: torch frame in the table frame W, q (..., n) rad -> (..., 4, 4), m."""
        q = self._check(q)
        if q.ndim == 1:
            s = self.pose_one(q, jacobian=False)
            return self._T_of(s.R_W + (s.p_W,))
        return _inv_T(self.fk_work(q)) @ self.fk_tool(q)

    def tool_in_work(self, q: np.ndarray) -> ToolInWork:
        """T_W_tool (..., 4, 4) and the relative geometric Jacobian (..., 6, n) in W.

        The Jacobian maps qdot (rad/s) to the torch tip's velocity relative to the table
        (rows 0-2, m/s) and the torch's angular velocity relative to the table (rows 3-5, rad/s),
        both in W coordinates:
        ``J = blockdiag(R_B_W^T, R_B_W^T) [J_robot(tip), -(a x (p_tip - o_a); a)]``,
        with a, o_a the positioner axis and a point on it (the table point under the tip moves
        with a x (p - o_a) per rad/s of the table; the relative velocity subtracts it).
        """
        q = self._check(q)
        if q.ndim == 1:
            s = self.pose_one(q)
            return ToolInWork(T=self._T_of(s.R_W + (s.p_W,)), J=np.array(s.jac).T.copy())
        nr = self.robot.n
        chain = self.robot.chain
        F = chain.frames(q[..., :nr])  # (..., 6, 4, 4), computed once for FK and Jacobian
        T_B_tool = F[..., -1, :, :] @ chain.T_flange
        T_B_W = self.positioner.chain.fk(q[..., nr:])
        p = T_B_tool[..., :3, 3]
        # standard DH: joint i turns about z of frame i-1 (frame 0 = T_base)
        base = np.broadcast_to(chain.T_base, F.shape[:-3] + (1, 4, 4))
        prev = np.concatenate([base, F[..., :-1, :, :]], axis=-3)
        z, o_r = prev[..., :, :3, 2], prev[..., :, :3, 3]  # (..., 6, 3)
        sg = chain.signs
        if np.any(sg < 0):  # each axis in the direction of positive q
            z = z * sg[:, None]
        Jr = np.concatenate([np.swapaxes(np.cross(z, p[..., None, :] - o_r), -1, -2),
                             np.swapaxes(z, -1, -2)], axis=-2)  # (..., 6, 6)
        a, o = self.positioner_axes(q)  # (..., n_p, 3)
        Jp = np.concatenate([np.cross(a, p[..., None, :] - o), a], axis=-1)  # (..., n_p, 6)
        Jb = np.concatenate([Jr, -np.swapaxes(Jp, -1, -2)], axis=-1)  # (..., 6, n) in B
        Rt = np.swapaxes(T_B_W[..., :3, :3], -1, -2)
        J = np.empty_like(Jb)
        J[..., :3, :] = Rt @ Jb[..., :3, :]
        J[..., 3:, :] = Rt @ Jb[..., 3:, :]
        return ToolInWork(T=_inv_T(T_B_W) @ T_B_tool, J=J)

    def jacobian_in_work(self, q: np.ndarray) -> np.ndarray:
        """Relative geometric Jacobian (..., 6, n) of the torch in W (see ``tool_in_work``)."""
        return self.tool_in_work(q).J

    def in_range(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """True where every joint of q (..., n) lies within its range."""
        q = self._check(q)
        return np.all((q >= self.lower - tol) & (q <= self.upper + tol), axis=-1)


#: positioner names a scene may give
POSITIONERS = ("rotary_1axis", "tilt_rotate_2axis")


def make_cell(torch_tilt: float = TORCH_TILT, positioner: str = "rotary_1axis",
              robot: SerialModel | None = None) -> RedundantCell:
    """The robot + positioner cell: the FD-V8 with its torch tilt (or ``robot``, e.g. an
    :func:`arm_model`), and the paper's one-axis table or a tilt-rotate positioner."""
    if positioner not in POSITIONERS:
        raise InputError(f"unknown positioner {positioner!r}; available: {', '.join(POSITIONERS)}")
    pos = make_positioner() if positioner == "rotary_1axis" else make_tilt_rotate_positioner()
    return RedundantCell(robot=make_fdv8(torch_tilt) if robot is None else robot,
                         positioner=pos)
