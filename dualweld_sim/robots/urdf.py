"""6-axis serial arms from URDF files (parsed with yourdfpy).

``load_robot(path)`` reads the serial chain base link -> tool link (six revolute joints with
position and velocity limits; anything else is refused with an :class:`InputError` naming the
problem), then recognises its structure:

1. a modified-DH description (Craig, as :class:`~dualweld_sim.kinematics.dh.DHChain` with a fixed
   ``T_base`` and ``T_flange``) is extracted from the joint axis lines at q = 0 (common normals
   between consecutive axes) and verified against the URDF's own forward kinematics at random
   in-range configurations (to 1e-9 m / 1e-9);
2. if it verifies and has a layout one of the closed-form solvers accepts
   (:mod:`dualweld_sim.kinematics.closed_form`: the ortho-parallel spherical wrist, or the
   UR-type offset wrist), the result is a :class:`UrdfArm` -- an :class:`Arm`, with the exact
   8-branch IK -- and ``ik_method == "closed_form"``;
3. otherwise a :class:`UrdfRobot` with the same fk / jacobian / limits / ik / track interface,
   whose IK is the damped least-squares Newton solver of :mod:`dualweld_sim.kinematics.dls`
   (``ik_method == "dls"``; ``urdf.layout_problem`` says why the closed form does not apply).

Frames: poses are tool-link frames in the base-link frame, metres and radians. Joint i of the
chain is the i-th revolute joint from the base; its angle is the URDF joint position (no sign
change, no offset: the DH description carries per-joint signs and offsets instead), so q means
the same thing to yourdfpy, MuJoCo's URDF import and this module.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..kinematics import branches, closed_form, dls
from ..kinematics.dh import DHChain, DHConvention, DHRow
from .arm import Arm, JointLimits

log = logging.getLogger(__name__)

N_JOINTS = 6
#: DLS tracking longer than this (s) reports its progress every this many seconds
PROGRESS_S = 5.0
#: a closed-form URDF arm whose DH description misses the URDF FK by more than this (m /
#: rotation entry) has its IK solutions polished on the URDF chain, by this many Newton steps
POLISH_ABOVE = 1e-13
POLISH_STEPS = 2
#: DH extraction must reproduce the URDF FK to this (m for positions, rotation-matrix entries)
VERIFY_TOL = 1e-9
#: random configurations used for that check
VERIFY_SAMPLES = 64
#: |z_i x z_i+1| below this: parallel axes; common-normal lengths below LENGTH_EPS: intersecting
PARALLEL_EPS = 1e-9
LENGTH_EPS = 1e-10
#: extracted lengths (m) and angles (rad) this close to 0 / a multiple of 90 deg are snapped
#: onto it: real URDFs write pi/2 rounded (ur_description: rpy 1.570796327, 2e-10 off), which
#: would otherwise miss the closed-form layouts; the snapped chain must still reproduce the
#: URDF's FK to VERIFY_TOL
SNAP_EPS = 1e-9
#: alpha_0..alpha_5 of the closed-form layout (ik_spherical); x-axis signs are chosen to meet it
_LAYOUT_ALPHA = np.deg2rad([0.0, -90.0, 0.0, -90.0, 90.0, -90.0])


# ---------------------------------------------------------------------------------------------
# The URDF chain and its own forward kinematics
# ---------------------------------------------------------------------------------------------
def _skew(axis: np.ndarray) -> np.ndarray:
    x, y, z = axis
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _axis_rotation(K: np.ndarray, K2: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rotations (..., 4, 4) by q (...) about a unit axis with skew matrix K, K2 = K @ K
    (Rodrigues: I + sin q K + (1 - cos q) K^2)."""
    s, c = np.sin(q)[..., None, None], np.cos(q)[..., None, None]
    out = np.zeros(np.shape(q) + (4, 4))
    out[..., :3, :3] = _EYE3 + s * K + (1.0 - c) * K2
    out[..., 3, 3] = 1.0
    return out


_EYE3 = np.eye(3)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (broadcasting), without np.cross's overhead."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


@dataclass(frozen=True)
class UrdfChain:
    """A serial revolute chain as the URDF states it (batched FK and geometric Jacobian).

    ``T_base``: base link -> parent link of joint 1 (fixed joints folded in); ``origins`` (n, 4, 4):
    parent link frame of joint i (= child frame of joint i-1) -> joint i frame at q = 0, fixed
    joints between them folded in; ``axes`` (n, 3): unit joint axes in the joint frames;
    ``T_tool``: child frame of joint n -> tool link.
    """

    origins: np.ndarray
    axes: np.ndarray
    T_base: np.ndarray = field(default_factory=lambda: np.eye(4))
    T_tool: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self) -> None:
        K = np.array([_skew(a) for a in self.axes])
        object.__setattr__(self, "_K", K)
        object.__setattr__(self, "_K2", K @ K)

    @property
    def n(self) -> int:
        return len(self.axes)

    def frames(self, q: np.ndarray) -> np.ndarray:
        """Frame of every joint's child link in the base link frame: (..., n, 4, 4)."""
        q = np.asarray(q, dtype=float)
        if q.shape[-1] != self.n:
            raise ValueError(f"expected joint vectors of length {self.n}, got shape {q.shape}")
        out = np.empty(q.shape[:-1] + (self.n, 4, 4))
        T = np.broadcast_to(self.T_base, q.shape[:-1] + (4, 4))
        for i in range(self.n):  # loop over joints, never over poses
            T = T @ self.origins[i] @ _axis_rotation(self._K[i], self._K2[i], q[..., i])
            out[..., i, :, :] = T
        return out

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Tool-link pose in the base link frame: q (..., n) rad -> (..., 4, 4), metres."""
        return self.frames(q)[..., -1, :, :] @ self.T_tool

    def joint_axes(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint axes and points on them in the base frame: two arrays (..., n, 3)."""
        F = self.frames(q)
        return np.einsum("...ij,...j->...i", F[..., :3, :3], self.axes), F[..., :3, 3]

    def jacobian(self, q: np.ndarray, tool: np.ndarray | None = None) -> np.ndarray:
        """Geometric Jacobian (..., 6, n) of a point fixed to the tool link (``tool``, m, in it)."""
        return self.fk_jac(q, tool)[1]

    def fk_jac(self, q: np.ndarray, tool: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """Tool pose (..., 4, 4) and geometric Jacobian (..., 6, n) in one pass."""
        q = np.asarray(q, dtype=float)
        F = self.frames(q)
        T = F[..., -1, :, :] @ self.T_tool
        p = T[..., :3, 3]
        if tool is not None:
            p = p + np.einsum("...ij,j->...i", T[..., :3, :3], np.asarray(tool, dtype=float))
        z = np.einsum("...ij,...j->...i", F[..., :3, :3], self.axes)
        o = F[..., :3, 3]
        J = np.empty(q.shape[:-1] + (6, self.n))
        J[..., :3, :] = np.swapaxes(_cross(z, p[..., None, :] - o), -1, -2)
        J[..., 3:, :] = np.swapaxes(z, -1, -2)
        return T, J


@dataclass(frozen=True)
class UrdfInfo:
    """What was read from the URDF and what the structure analysis found."""

    path: Path | None
    robot_name: str
    base_link: str
    tool_link: str
    joint_names: tuple[str, ...]
    #: the child link of each chain joint
    link_names: tuple[str, ...]
    chain: UrdfChain
    #: joint torque limits (N m) from <limit effort>, NaN where absent; damping/friction per joint
    effort: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    #: the verified modified-DH description, or None when extraction failed verification
    dh: DHChain | None
    #: largest FK difference DH vs URDF over the verification samples (m, rotation entries)
    dh_error: tuple[float, float]
    #: None when the closed-form layout holds, else why it does not
    layout_problem: str | None


# ---------------------------------------------------------------------------------------------
# Parsing and structure checks
# ---------------------------------------------------------------------------------------------
def _load_urdf(source: str | Path):
    import yourdfpy  # imported here: trimesh and lxml are only needed for URDF robots

    path = Path(source)
    if not path.is_file():
        raise InputError(f"URDF file {str(path)!r} does not exist")
    try:
        return yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                  build_collision_scene_graph=False,
                                  load_collision_meshes=False)
    except Exception as exc:  # yourdfpy / lxml raise many kinds
        raise InputError(f"cannot parse URDF {str(path)!r}: {exc}") from exc


def _origin(joint, where: str = "URDF") -> np.ndarray:
    """The joint's origin as a 4x4 (identity when absent); InputError for a malformed one."""
    if joint.origin is None:
        return np.eye(4)
    try:
        T = np.asarray(joint.origin, dtype=float)
    except (TypeError, ValueError):
        T = np.zeros(0)
    if T.shape != (4, 4):
        raise InputError(f"{where}: joint {joint.name!r} has a malformed <origin> (xyz and rpy "
                         "take three numbers each)")
    return T


def _axis(joint, where: str) -> np.ndarray:
    """The joint's unit axis (x when absent); InputError unless three numbers, not all 0."""
    try:
        axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0),
                          dtype=float)
    except (TypeError, ValueError):
        axis = np.zeros(0)
    if axis.shape != (3,):
        raise InputError(f"{where}: joint {joint.name!r} has a malformed <axis> (xyz takes "
                         "three numbers)")
    norm = float(np.linalg.norm(axis))
    if not norm > 0:
        raise InputError(f"{where}: joint {joint.name!r} has a zero axis")
    return axis / norm


def _dyn(joint, attr: str) -> float:
    d = joint.dynamics
    v = None if d is None else getattr(d, attr, None)
    try:
        return 0.0 if v is None else float(v)
    except (TypeError, ValueError):
        return 0.0


def _non_finite(v) -> bool:
    """True if ``v`` (a number, an array or None) holds a NaN or infinite value."""
    if v is None:
        return False
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        return False
    return not bool(np.all(np.isfinite(a)))


def _refuse_non_finite(robot, where: str) -> None:
    """InputError naming the element of the first NaN or infinite number: a joint's origin,
    axis, limits or dynamics, a link's inertial origin, mass or inertia, a visual's or
    collision's origin."""
    for j in robot.joints:
        items = [("<origin>", j.origin), ("<axis>", j.axis)]
        if j.limit is not None:
            items += [(f"<limit {a}>", getattr(j.limit, a, None))
                      for a in ("lower", "upper", "velocity", "effort")]
        if j.dynamics is not None:
            items += [(f"<dynamics {a}>", getattr(j.dynamics, a, None))
                      for a in ("damping", "friction")]
        for what, v in items:
            if _non_finite(v):
                raise InputError(f"{where}: joint {j.name!r} {what} has a NaN or infinite "
                                 "value")
    for lk in robot.links:
        items = []
        if lk.inertial is not None:
            items += [("<inertial> <origin>", lk.inertial.origin),
                      ("<inertial> <mass>", lk.inertial.mass),
                      ("<inertial> <inertia>", lk.inertial.inertia)]
        for kind in ("visuals", "collisions"):
            items += [(f"<{kind[:-1]}> <origin>", e.origin) for e in getattr(lk, kind, ()) or ()]
        for what, v in items:
            if _non_finite(v):
                raise InputError(f"{where}: link {lk.name!r} {what} has a NaN or infinite value")


def parse_chain(source: str | Path, base_link: str | None = None, tool_link: str | None = None
                ) -> tuple[UrdfChain, dict]:
    """Read the serial chain of a 6-axis arm from a URDF file.

    Returns the chain and a dict of what was read (names, limits, dynamics). Raises InputError
    for anything but six revolute joints with position and velocity limits on one path from the
    base link (``base_link``, default the root link) to the tool link (``tool_link``, default the
    single leaf link below the last joint).
    """
    urdf = _load_urdf(source)
    robot = urdf.robot
    where = f"URDF {Path(source).name!r}"
    _refuse_non_finite(robot, where)
    links = [lk.name for lk in robot.links]
    link_set = set(links)
    joints = list(robot.joints)
    parent_joint: dict[str, object] = {}
    children: dict[str, list] = {name: [] for name in links}
    for j in joints:
        for end in (j.parent, j.child):
            if end not in link_set:
                raise InputError(f"{where}: joint {j.name!r} refers to unknown link {end!r}")
        if j.child in parent_joint:
            raise InputError(f"{where}: link {j.child!r} is the child of two joints "
                             f"({parent_joint[j.child].name!r}, {j.name!r}); not a tree")
        parent_joint[j.child] = j
        children[j.parent].append(j)
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        raise InputError(f"{where}: needs exactly one root link, found "
                         f"{len(roots)} ({', '.join(roots) or 'a cycle'})")
    root = roots[0]

    # joint types first: they give the clearest message
    movable = [j for j in joints if j.type != "fixed"]
    for j in movable:
        if j.type == "prismatic":
            raise InputError(f"{where}: joint {j.name!r} is prismatic; only revolute joints "
                             "are supported (6-axis serial arms)")
        if j.type == "continuous":
            raise InputError(f"{where}: joint {j.name!r} is continuous, i.e. has no position "
                             "limits; give it type revolute with <limit lower upper>")
        if j.type != "revolute":
            raise InputError(f"{where}: joint {j.name!r} has type {j.type!r}; only revolute "
                             "(and fixed) joints are supported")
        if j.mimic is not None:
            raise InputError(f"{where}: joint {j.name!r} mimics {j.mimic.joint!r}; coupled "
                             "joints are not supported")

    def path_from_root(link: str) -> list:
        out = []
        while link in parent_joint:
            j = parent_joint[link]
            out.append(j)
            link = j.parent
        return out[::-1]

    # one path: every movable joint is an ancestor of (or is) the deepest one
    if movable:
        paths = {j.name: path_from_root(j.child) for j in movable}
        deepest = max(movable, key=lambda j: len(paths[j.name]))
        on_path = {j.name for j in paths[deepest.name]}
        off = [j for j in movable if j.name not in on_path]
        if off:
            a, b = off[0], deepest
            pa, pb = paths[a.name], paths[b.name]
            k = 0
            while k < min(len(pa), len(pb)) and pa[k] is pb[k]:
                k += 1
            split = pa[k].parent
            raise InputError(f"{where}: not a serial chain: joints {a.name!r} and {b.name!r} "
                             f"are on different branches, which split at link {split!r}")
    if len(movable) != N_JOINTS:
        raise InputError(f"{where}: has {len(movable)} actuated joints; a 6-axis arm needs "
                         f"exactly {N_JOINTS}")
    chain_joints = [j for j in paths[deepest.name] if j.type != "fixed"]

    # base and tool links
    base = root if base_link is None else base_link
    if base not in link_set:
        raise InputError(f"{where}: base link {base!r} is not in the URDF")
    above_first = {root} | {j.parent for j in path_from_root(chain_joints[0].parent)} \
        | {chain_joints[0].parent}
    if base not in above_first:
        raise InputError(f"{where}: base link {base!r} is not above the first joint "
                         f"{chain_joints[0].name!r}")
    last_child = chain_joints[-1].child

    def subtree_leaves(link: str) -> list[str]:
        kids = children[link]
        if not kids:
            return [link]
        return [leaf for j in kids for leaf in subtree_leaves(j.child)]

    if tool_link is None:
        leaves = subtree_leaves(last_child)
        if len(leaves) != 1:
            raise InputError(f"{where}: several links end the chain below joint "
                             f"{chain_joints[-1].name!r} ({', '.join(leaves)}); pass tool_link")
        tool = leaves[0]
    else:
        tool = tool_link
        if tool not in link_set:
            raise InputError(f"{where}: tool link {tool!r} is not in the URDF")
    tool_path = path_from_root(tool)
    if chain_joints[-1] not in tool_path:
        raise InputError(f"{where}: tool link {tool!r} is not below the last joint "
                         f"{chain_joints[-1].name!r}")

    # limits
    lower, upper, speed, effort = [], [], [], []
    for j in chain_joints:
        lim = j.limit
        if lim is None:
            raise InputError(f"{where}: joint {j.name!r} has no <limit>; position limits and "
                             "a velocity limit are needed")
        if lim.lower is None or lim.upper is None:
            raise InputError(f"{where}: joint {j.name!r} is missing its position limits "
                             "(<limit lower=... upper=...>)")
        if not lim.lower < lim.upper:
            raise InputError(f"{where}: joint {j.name!r} has an empty range "
                             f"[{lim.lower}, {lim.upper}]")
        if lim.velocity is None or not lim.velocity > 0:
            raise InputError(f"{where}: joint {j.name!r} is missing its velocity limit "
                             "(<limit velocity=...> > 0, rad/s)")
        lower.append(lim.lower)
        upper.append(lim.upper)
        speed.append(lim.velocity)
        effort.append(np.nan if lim.effort is None else lim.effort)

    # fold the fixed joints into the chain's transforms
    def fixed_product(from_link: str, to_link: str) -> np.ndarray:
        """Product of the (fixed) joint origins from ``from_link`` down to ``to_link``."""
        seq = []
        link = to_link
        while link != from_link:
            j = parent_joint[link]
            if j.type != "fixed":
                raise AssertionError("movable joint inside a fixed segment")
            seq.append(_origin(j, where))
            link = j.parent
        T = np.eye(4)
        for O in seq[::-1]:
            T = T @ O
        return T

    origins, axes = [], []
    prev_child = base
    for j in chain_joints:
        axis = _axis(j, where)
        origins.append(fixed_product(prev_child, j.parent) @ _origin(j, where))
        axes.append(axis)
        prev_child = j.child
    T_base = np.eye(4)
    chain = UrdfChain(origins=np.array(origins), axes=np.array(axes), T_base=T_base,
                      T_tool=fixed_product(last_child, tool))
    info = {
        "robot_name": robot.name,
        "base_link": base,
        "tool_link": tool,
        "joint_names": tuple(j.name for j in chain_joints),
        "link_names": tuple(j.child for j in chain_joints),
        "lower": np.array(lower, dtype=float),
        "upper": np.array(upper, dtype=float),
        "velocity": np.array(speed, dtype=float),
        "effort": np.array(effort, dtype=float),
        "damping": np.array([_dyn(j, "damping") for j in chain_joints]),
        "friction": np.array([_dyn(j, "friction") for j in chain_joints]),
    }
    return chain, info


# ---------------------------------------------------------------------------------------------
# Modified DH from the axis lines
# ---------------------------------------------------------------------------------------------
def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _perp(v: np.ndarray, z: np.ndarray) -> np.ndarray | None:
    """Unit part of v perpendicular to unit z, None if v is (nearly) along z."""
    w = v - (v @ z) * z
    nw = np.linalg.norm(w)
    return None if nw < 1e-9 else w / nw


def _any_perp(z: np.ndarray) -> np.ndarray:
    e = np.eye(3)[int(np.argmin(np.abs(z)))]
    return _unit(e - (e @ z) * z)


def _snap_len(x: float) -> float:
    return 0.0 if abs(x) < SNAP_EPS else float(x) + 0.0  # + 0.0: no -0.0


def _snap_angle(x: float) -> float:
    """x snapped onto a multiple of 90 deg within SNAP_EPS, in (-pi, pi]."""
    snapped = float(np.round(x / (np.pi / 2)) * (np.pi / 2))
    if abs(x - snapped) < SNAP_EPS:
        x = snapped
    if x <= -np.pi or x > np.pi:
        x = float(np.pi - np.mod(np.pi - x, 2.0 * np.pi))
    return float(x) + 0.0  # + 0.0: no -0.0


def joint_signs(z: np.ndarray) -> np.ndarray:
    """DH joint signs (n,) for joint axes z (n, 3) (unit, at q = 0): +1, except -1 for a joint
    whose axis is parallel to and points against the previous joint's DH z (after that one's
    own sign), so that consecutive parallel axes have alpha = 0, never 180 deg (the closed-form
    layouts need alpha_2 = 0; Fanuc and Motoman joint 3 turns against joint 2)."""
    n = len(z)
    signs = np.ones(n)
    for i in range(n - 1):
        zi = z[i] * signs[i]
        if np.linalg.norm(np.cross(zi, z[i + 1])) <= PARALLEL_EPS and zi @ z[i + 1] < 0:
            signs[i + 1] = -1.0
    return signs


def extract_mdh(chain: UrdfChain) -> DHChain:
    """A modified-DH chain (Craig) with the same FK as ``chain`` (to be verified by the caller).

    Standard axis-line construction at q = 0: z_i is joint i's axis, in its URDF direction
    (theta_i = q_i + offset_i) unless it is parallel to and against the previous DH z, then
    reversed (theta_i = -q_i + offset_i, see :func:`joint_signs`), x_i the common normal from axis i to axis i+1 and frame i's
    origin its foot on axis i. Parallel axes: the normal through the foot of the previous normal
    (d_i = 0); intersecting axes: x_i = +-(z_i x z_i+1). Frame 0 is frame 1 at q = 0 (alpha_0 =
    a_0 = d_1 = 0) and ``T_base`` places it; frame n sits where the tool origin projects onto the
    last axis with x_n along the tool's x, and ``T_flange`` is the rest. Where a sign of x_i is
    free (it flips alpha_i and a_i) it is chosen to match the closed-form layout's alphas, else
    so that a_i >= 0.
    """
    n = chain.n
    F = chain.frames(np.zeros(n))
    z = np.einsum("nij,nj->ni", F[:, :3, :3], chain.axes)
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    signs = joint_signs(z)
    z = z * signs[:, None]
    p = F[:, :3, 3]
    T_tool = F[-1] @ chain.T_tool
    o = np.zeros((n, 3))
    x = np.zeros((n, 3))
    # h: where the previous common normal meets axis i (frame 1: the base origin's projection)
    h = p[0] + ((np.zeros(3) - p[0]) @ z[0]) * z[0]
    for i in range(n - 1):
        zi, zj = z[i], z[i + 1]
        c = np.cross(zi, zj)
        sc = float(np.linalg.norm(c))
        if sc > PARALLEL_EPS:
            w = p[i] - p[i + 1]
            b, d, e = zi @ zj, zi @ w, zj @ w
            den = 1.0 - b * b
            s = (b * e - d) / den
            t = (e - b * d) / den
            fi, fj = p[i] + s * zi, p[i + 1] + t * zj
            nv = fj - fi
            dist = float(np.linalg.norm(nv))
            o[i] = fi
            if dist < LENGTH_EPS:
                x[i] = c / sc
                h = fi
            else:
                x[i] = nv / dist
                h = fj
        else:
            o[i] = p[i] + ((h - p[i]) @ zi) * zi
            v = p[i + 1] - o[i]
            nv = v - (v @ zi) * zi
            dist = float(np.linalg.norm(nv))
            if dist < LENGTH_EPS:  # coincident axes: any normal; keep the previous x if we can
                prev = _perp(x[i - 1], zi) if i > 0 else None
                x[i] = prev if prev is not None else _any_perp(zi)
                h = o[i]
            else:
                x[i] = nv / dist
                h = o[i] + nv
        # free sign of x_i: meet the layout alpha when it is +-90 deg (6R), else keep a_i >= 0
        if n == N_JOINTS:
            alpha = np.arctan2(np.cross(zi, zj) @ x[i], zi @ zj)
            target = _LAYOUT_ALPHA[i + 1]
            if target != 0.0 and abs(alpha + target) < abs(alpha - target):
                x[i] = -x[i]
    # last frame: origin = tool origin projected onto the last axis, x along the tool's x
    zl = z[-1]
    o[-1] = p[-1] + ((T_tool[:3, 3] - p[-1]) @ zl) * zl
    xl = _perp(T_tool[:3, 0], zl)
    if xl is None:
        xl = _perp(T_tool[:3, 1], zl)
    x[-1] = xl if xl is not None else _any_perp(zl)

    frames = np.zeros((n, 4, 4))
    for i in range(n):
        frames[i, :3, 0] = x[i]
        frames[i, :3, 1] = np.cross(z[i], x[i])
        frames[i, :3, 2] = z[i]
        frames[i, :3, 3] = o[i]
        frames[i, 3, 3] = 1.0
    rows = [DHRow(alpha=0.0, a=0.0, d=0.0, theta_offset=0.0, sign=float(signs[0]))]
    for i in range(1, n):
        T = np.linalg.inv(frames[i - 1]) @ frames[i]
        R, t = T[:3, :3], T[:3, 3]
        alpha = _snap_angle(float(np.arctan2(-R[1, 2], R[2, 2])))
        theta = _snap_angle(float(np.arctan2(-R[0, 1], R[0, 0])))
        a = _snap_len(float(t[0]))
        d = _snap_len(float(-np.sin(alpha) * t[1] + np.cos(alpha) * t[2]))
        rows.append(DHRow(alpha=alpha, a=a, d=d, theta_offset=theta, sign=float(signs[i])))
    T_base = frames[0].copy()
    T_flange = np.linalg.inv(frames[-1]) @ T_tool
    return DHChain(rows=tuple(rows), convention=DHConvention.MODIFIED, T_base=T_base,
                   T_flange=T_flange)


def fk_difference(chain: UrdfChain, other, q: np.ndarray) -> tuple[float, float]:
    """Largest differences (position m, rotation-matrix entry) of chain.fk vs other.fk at q."""
    A, B = chain.fk(q), other.fk(q)
    return (float(np.abs(A[..., :3, 3] - B[..., :3, 3]).max()),
            float(np.abs(A[..., :3, :3] - B[..., :3, :3]).max()))


def _verification_configs(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    rng = np.random.default_rng(12345)
    q = rng.uniform(lower, upper, size=(VERIFY_SAMPLES, len(lower)))
    return np.vstack([np.zeros(len(lower)), q])


# ---------------------------------------------------------------------------------------------
# Robots
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class UrdfArm(Arm):
    """An :class:`Arm` read from a URDF whose DH description has the closed-form layout.

    Where the DH description matches the URDF only to round-off of the URDF's own numbers (a
    rounded pi/2 in an rpy: more than POLISH_ABOVE), each closed-form solution is polished by
    POLISH_STEPS Newton step(s) on the URDF chain's pose error, so the solutions are the URDF arm's, not the
    DH arm's (1e-10 apart in pose, up to 1e-5 rad in joints near a singularity).
    """

    ik_method: str = "closed_form"
    urdf: UrdfInfo | None = None

    def _solve(self, T: np.ndarray, free_ref: np.ndarray | float
               ) -> tuple[np.ndarray, np.ndarray]:
        q, reach = super()._solve(T, free_ref)
        if self.urdf is None or max(self.urdf.dh_error) <= POLISH_ABOVE:
            return q, reach
        T = np.asarray(T, dtype=float)
        Tt = np.broadcast_to(T[..., None, :, :], q.shape[:-1] + (4, 4))
        flat_q, flat_T = q[reach], Tt[reach]
        for _ in range(POLISH_STEPS):
            # the URDF's pose error; the DH Jacobian (1e-10 from the URDF's: the step still
            # cuts the error to ~1e-20)
            e = dls.pose_error(self.urdf.chain.fk(flat_q), flat_T)
            J = self.chain.jacobian(flat_q)
            flat_q = flat_q + dls._damped_step(J, e, np.full(len(flat_q), 1e-12))
        q = q.copy()
        q[reach] = np.pi - np.mod(np.pi - flat_q, 2.0 * np.pi)
        return q, reach


@dataclass(frozen=True)
class UrdfRobot:
    """A 6-axis URDF arm without closed-form IK: same fk / jacobian / limits / ik / track as Arm,
    IK by damped least squares (:mod:`dualweld_sim.kinematics.dls`)."""

    name: str
    urdf: UrdfInfo
    limits: JointLimits
    description: str = ""
    ik_weights: np.ndarray | None = field(default=None)
    ik_method: str = "dls"
    #: default number of pseudo-random seeds per IK call (plus q_ref when given)
    n_seeds: int = dls.DEFAULT_N_SEEDS

    @property
    def chain(self) -> UrdfChain:
        return self.urdf.chain

    @property
    def ik_description(self) -> str:
        """Which IK this robot gets and why (``scene check``)."""
        why = self.urdf.layout_problem or "closed form not requested (force_dls)"
        return (f"damped least squares, numeric: may miss solutions, ~10 ms per pose "
                f"(no closed form: {why})")

    @property
    def n(self) -> int:
        return self.urdf.chain.n

    @property
    def weights(self) -> np.ndarray:
        return self.ik_weights if self.ik_weights is not None else 1.0 / self.limits.max_speed

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Tool-link pose(s): q (..., 6) rad -> (..., 4, 4) in the base frame, metres."""
        return self.urdf.chain.fk(q)

    def jacobian(self, q: np.ndarray, tool: np.ndarray | None = None) -> np.ndarray:
        """Geometric Jacobian (..., 6, 6) of a tool-fixed point (``tool`` in tool frame, m)."""
        return self.urdf.chain.jacobian(q, tool)

    def in_range(self, q: np.ndarray) -> np.ndarray:
        """True where q (..., 6) lies within the joint ranges."""
        return branches.in_range(q, self.limits.lower, self.limits.upper)

    def _fk_jac(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.urdf.chain.fk_jac(q)

    def ik(self, T: np.ndarray, q_ref: np.ndarray | None = None, *,
           seeds: np.ndarray | None = None, n_seeds: int | None = None,
           twins: bool = True) -> np.ndarray:
        """In-range joint vectors reaching the single pose T (4, 4): (k, 6), k may be 0.

        Like ``Arm.ik``: +-2pi twins included (``twins``), sorted by weighted distance to
        ``q_ref`` when given. Found by DLS from ``seeds`` (default q_ref and ``n_seeds``
        fixed pseudo-random starts), so a solution may be missed; each returned one reaches T to
        1e-10 m / 1e-10 rad.
        """
        return dls.ik(self._fk_jac, T, self.limits.lower, self.limits.upper, q_ref=q_ref,
                      weights=self.weights, seeds=seeds,
                      n_seeds=self.n_seeds if n_seeds is None else n_seeds, twins=twins)

    def ik_branches(self, T: np.ndarray, theta4_ref: np.ndarray | float = 0.0,
                    max_solutions: int = 8) -> tuple[np.ndarray, np.ndarray]:
        """Range-free solutions of poses T (..., 4, 4): q (..., 8, 6) in (-pi, pi], found mask.

        The DLS analogue of ``Arm.ik_branches`` (no joint-range check: tells "out of reach"
        from "out of range"); unfilled slots are NaN with mask False. ``theta4_ref`` is unused.
        """
        T = np.asarray(T, dtype=float)
        lead = T.shape[:-2]
        flat = T.reshape((-1, 4, 4))
        big = np.full(self.n, 2.0 * np.pi)
        q = np.full((len(flat), max_solutions, self.n), np.nan)
        ok = np.zeros((len(flat), max_solutions), dtype=bool)
        for k, Tk in enumerate(flat):
            sols = dls.ik(self._fk_jac, Tk, -big, big, n_seeds=self.n_seeds, twins=False)
            sols = dls.unique(np.pi - np.mod(np.pi - sols, 2.0 * np.pi),
                              period=True)[:max_solutions]
            q[k, :len(sols)] = sols
            ok[k, :len(sols)] = True
        return q.reshape(lead + (max_solutions, self.n)), ok.reshape(lead + (max_solutions,))

    def track(self, T: np.ndarray, q_start: np.ndarray) -> branches.TrackResult:
        """Continuous joint path through poses T (N, 4, 4) from q_start (6,) or (C, 6).

        Each sample is a Newton continuation from the previous one (all C tracks in one batched
        DLS call per sample); where that fails, the in-range DLS solution nearest (weighted) to
        the previous sample is taken; where none exists the previous joints are held and ``ok``
        is False. ``branch`` is 0 (-1 where none). A track longer than PROGRESS_S logs its
        progress (a warning, so the command line shows it) every PROGRESS_S seconds.
        """
        T = np.asarray(T, dtype=float)
        q_start = np.asarray(q_start, dtype=float)
        single = q_start.ndim == 1
        starts = np.atleast_2d(q_start)
        lo, hi = self.limits.lower, self.limits.upper
        N, C = len(T), len(starts)
        q = np.empty((C, N, self.n))
        ok = np.zeros((C, N), dtype=bool)
        step = np.zeros((C, N))
        prev = np.clip(starts, lo, hi)
        t0 = last = time.perf_counter()
        for i in range(N):
            new = prev.copy()
            found = np.zeros(C, dtype=bool)
            if C:
                r = dls.solve(self._fk_jac, T[i], lo, hi, prev, max_iter=60)
                new[r.converged] = r.q[r.converged]
                found |= r.converged
            for c in np.flatnonzero(~found):
                sols = self.ik(T[i], q_ref=prev[c])
                if len(sols):
                    new[c], found[c] = sols[0], True
            q[:, i], ok[:, i] = new, found
            if i:
                step[:, i] = np.max(np.abs(new - prev), axis=-1)
            prev = new
            now = time.perf_counter()
            if now - last >= PROGRESS_S:
                last = now
                log.warning("%s: DLS tracking (no closed-form IK), sample %d of %d for %d "
                            "start configuration(s), %.0f s so far", self.name, i + 1, N, C,
                            now - t0)
        res = branches.TrackResult(q=q, branch=np.where(ok, 0, -1), ok=ok, max_step=step)
        return res.row(0) if single else res


def _build_info(source: str | Path, base_link: str | None, tool_link: str | None
                ) -> tuple[UrdfInfo, dict]:
    chain, info = parse_chain(source, base_link, tool_link)
    qs = _verification_configs(info["lower"], info["upper"])
    dh: DHChain | None = None
    problem: str | None = None
    err = (np.inf, np.inf)
    try:
        cand = extract_mdh(chain)
        err = fk_difference(chain, cand, qs)
        if max(err) <= VERIFY_TOL:
            dh = cand
        else:
            problem = (f"the extracted DH chain misses the URDF FK by {err[0]:.3g} m / "
                       f"{err[1]:.3g}")
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
        problem = f"DH extraction failed: {exc}"
    if dh is not None:
        try:
            closed_form.select(dh)
        except ValueError as exc:
            problem = str(exc)
    out = UrdfInfo(path=Path(source), robot_name=info["robot_name"], base_link=info["base_link"],
                   tool_link=info["tool_link"], joint_names=info["joint_names"],
                   link_names=info["link_names"], chain=chain, effort=info["effort"],
                   damping=info["damping"], friction=info["friction"], dh=dh, dh_error=err,
                   layout_problem=problem)
    return out, info


def load_robot(source: str | Path, name: str | None = None, *, base_link: str | None = None,
               tool_link: str | None = None, ik_weights: np.ndarray | None = None,
               force_dls: bool = False) -> UrdfArm | UrdfRobot:
    """A robot model from a URDF file: :class:`UrdfArm` (closed-form IK) when the chain has the
    layout of a closed-form solver, else :class:`UrdfRobot` (DLS IK); ``.ik_method`` says
    which. ``force_dls`` takes the DLS path even when the closed form applies."""
    info, raw = _build_info(source, base_link, tool_link)
    limits = JointLimits(lower=raw["lower"], upper=raw["upper"], max_speed=raw["velocity"])
    name = name or info.robot_name
    where = f"{Path(source).name}, {info.base_link} -> {info.tool_link}"
    if info.dh is not None and info.layout_problem is None and not force_dls:
        solver = closed_form.select(info.dh)
        return UrdfArm(name=name, chain=info.dh, limits=limits,
                       description=f"URDF {where}; {solver.name} closed-form IK (extracted "
                                   "modified DH)",
                       ik_weights=ik_weights, ik_method="closed_form", urdf=info)
    return UrdfRobot(name=name, urdf=info, limits=limits,
                     description=f"URDF {where}; damped least-squares IK",
                     ik_weights=ik_weights)


__all__ = ["UrdfArm", "UrdfChain", "UrdfInfo", "UrdfRobot", "extract_mdh", "fk_difference",
           "load_robot", "parse_chain"]
