"""URDF -> MuJoCo model (``mujoco.MjSpec``) through MuJoCo's own URDF import.

``urdf_to_mjcf(path)`` checks the URDF with :func:`dualweld_sim.robots.urdf.parse_chain` (a
6-axis serial chain), imports it with ``mujoco.MjSpec.from_file`` (every link a body, visual geoms
kept: the ``<mujoco><compiler discardvisual="false" fusestatic="false"/></mujoco>`` extension,
added in memory when the file lacks it), and then makes it plug into the simulation code like the
generated MJCF models (``models/zhang2012_arm/zhang2012_arm.xml``):

* chain joints renamed ``joint1``..``joint6``, their child bodies ``link1``..``link6`` and the
  base link body ``base`` (``canonical_names``; the URDF names stay in ``spec`` userdata-free
  form in :attr:`UrdfMjcfNames`), a ``flange`` site on the tool link (its frame);
* default classes: ``<robot name>`` (joints with ``actuatorgravcomp``) and one class per axis
  ``axis<i>`` with its ``<position>`` servo gains (and armature, when given);
* ``<position>`` actuators ``act1``..``act6`` (ctrlrange = joint range) whose gains give a
  ``servo_hz`` servo with damping ratio ``damping_ratio`` on the effective joint inertia M_ii at
  the home pose (armature included), gravity compensation on every moving body (the
  controller's model feed-forward, counted against the URDF effort limits = actuatorfrcrange);
* visual geoms in group 2 (no contacts), collision geoms in group 3 (a mesh collides as its
  convex hull: ROS-Industrial collision meshes are hulls already); links whose collision geoms
  overlap at the home pose are a contact exclude (they touch by design); a ``home`` keyframe
  (q = 0 clipped into the ranges) and the implicitfast integrator.

Joint ranges, effort limits (``actuatorfrcrange``), damping and friction come from MuJoCo's URDF
import as they are; joint speed limits are not MuJoCo quantities (the planner checks them).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ..errors import InputError
from .description import prepare_urdf
from .urdf import parse_chain

#: compiler flags MuJoCo's URDF import needs to keep every link and visual
_NEEDED = {"discardvisual": "false", "fusestatic": "false"}


@dataclass(frozen=True)
class UrdfMjcfNames:
    """URDF names -> MuJoCo names of the converted chain (joints, bodies, tool link)."""

    joints: dict[str, str]
    bodies: dict[str, str]
    tool_body: str


def _spec_from_urdf(path: Path) -> mujoco.MjSpec:
    """MuJoCo's URDF import, with the compiler extension added in memory where missing."""
    try:
        tree = ET.parse(path)
    except ET.ParseError as exc:
        raise InputError(f"cannot parse URDF {str(path)!r}: {exc}") from exc
    root = tree.getroot()
    ext = root.find("mujoco")
    comp = None if ext is None else ext.find("compiler")
    if comp is not None and all(comp.get(k) == v for k, v in _NEEDED.items()):
        try:
            return mujoco.MjSpec.from_file(str(path))
        except Exception as exc:
            raise InputError(f"MuJoCo cannot import URDF {str(path)!r}: {exc}") from exc
    if ext is None:
        ext = ET.Element("mujoco")
        root.insert(0, ext)
    if comp is None:
        comp = ET.SubElement(ext, "compiler")
    for k, v in _NEEDED.items():
        comp.set(k, v)
    if comp.get("meshdir") is None:  # from_string resolves relative mesh files against this
        comp.set("meshdir", str(path.resolve().parent))
    try:
        return mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    except Exception as exc:
        raise InputError(f"MuJoCo cannot import URDF {str(path)!r}: {exc}") from exc


def _round_sig(x: float, digits: int = 3) -> float:
    if x == 0 or not np.isfinite(x):
        return float(x)
    return float(f"{x:.{digits}g}")


def urdf_to_mjcf(path: str | Path, *, name: str | None = None, base_link: str | None = None,
                 tool_link: str | None = None, package_path: str | Path | None = None,
                 servo_hz: float = 10.0,
                 damping_ratio: float = 1.0, armature: Sequence[float] | None = None,
                 canonical_names: bool = True, gravcomp: bool = True) -> mujoco.MjSpec:
    """The MuJoCo spec of a 6-axis URDF arm, ready for the simulation code (see module doc).

    ``armature`` (6,) kg m^2 (reflected rotor inertia; URDF has none) is added to the joints
    before the servo gains are sized. The returned spec's ``modelname`` is ``name`` (default
    the URDF robot name); :func:`names_of` gives the URDF -> MuJoCo name map.
    """
    prep = prepare_urdf(path, base_link, tool_link, package_path)
    path = prep.path
    _chain, info = parse_chain(path, base_link, prep.tool_link)
    spec = _spec_from_urdf(path)
    for m in spec.meshes:  # absolute: the spec may be attached to another, saved elsewhere
        if m.file and not Path(m.file).is_absolute():
            m.file = str(path.parent / m.file)
    spec.modelname = name or info["robot_name"]
    n = len(info["joint_names"])

    # -- names ---------------------------------------------------------------------------------
    jmap = {u: (f"joint{i + 1}" if canonical_names else u)
            for i, u in enumerate(info["joint_names"])}
    bmap = {info["base_link"]: "base" if canonical_names else info["base_link"]}
    for i, link in enumerate(info["link_names"]):
        bmap[link] = f"link{i + 1}" if canonical_names else link
    joints = []
    for u in info["joint_names"]:
        j = spec.joint(u)
        if j is None:
            raise InputError(f"MuJoCo's import of {path.name!r} has no joint {u!r}")
        joints.append(j)
    bodies = {}
    for u in bmap:
        b = spec.body(u)
        if b is None:
            raise InputError(f"MuJoCo's import of {path.name!r} has no body {u!r} (fused?)")
        bodies[u] = b
    tool = spec.body(info["tool_link"])
    if tool is None:
        raise InputError(f"MuJoCo's import of {path.name!r} has no body "
                         f"{info['tool_link']!r} for the tool link")
    # other links named like the canonical bodies (the ROS-Industrial ``base`` frame link):
    # renamed urdf_<name>
    for b in spec.bodies:
        if b.name in set(bmap.values()) and b.name not in bmap:
            b.name = f"urdf_{b.name}"
    for u, b in bodies.items():
        b.name = bmap[u]
    for u, j in zip(info["joint_names"], joints):
        j.name = jmap[u]

    # -- classes, gravity compensation, armature -------------------------------------------------
    robot_cls = spec.add_default(spec.modelname, spec.default)
    robot_cls.joint.actgravcomp = bool(gravcomp)
    axis_cls = [spec.add_default(f"axis{i + 1}", robot_cls) for i in range(n)]
    arm = np.zeros(n) if armature is None else np.asarray(armature, dtype=float)
    if arm.shape != (n,):
        raise InputError(f"armature needs {n} values, got {arm.shape}")
    for i, j in enumerate(joints):
        j.classname = axis_cls[i]
        j.actgravcomp = bool(gravcomp)
        if armature is not None:
            axis_cls[i].joint.armature = float(arm[i])
            j.armature = float(arm[i])
    if gravcomp:  # every body below the first joint moves
        first = joints[0].parent
        stack = [first]
        while stack:
            b = stack.pop()
            b.gravcomp = 1.0
            stack.extend(b.bodies)

    # -- geoms: visual group 2, collision group 3 (as the generated MJCF) ------------------------
    for g in spec.geoms:
        if g.contype == 0 and g.conaffinity == 0:
            g.group = 2
        else:
            g.group = 3
            g.contype, g.conaffinity = 1, 1

    # -- tool site and home ---------------------------------------------------------------------
    tool.add_site(name="flange", pos=[0.0, 0.0, 0.0], quat=[1.0, 0.0, 0.0, 0.0],
                  size=[0.01, 0.0, 0.0], rgba=[1.0, 0.0, 0.0, 1.0], group=4)
    lo, hi = info["lower"], info["upper"]
    home = np.clip(np.zeros(n), lo, hi)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST

    # -- servo gains from the effective inertia at home -----------------------------------------
    try:
        model = spec.compile()
    except Exception as exc:
        raise InputError(f"MuJoCo cannot compile the import of {path.name!r}: {exc}") from exc
    data = mujoco.MjData(model)
    qadr = np.array([model.jnt_qposadr[model.joint(jmap[u]).id] for u in info["joint_names"]])
    dadr = np.array([model.jnt_dofadr[model.joint(jmap[u]).id] for u in info["joint_names"]])
    data.qpos[qadr] = home
    mujoco.mj_forward(model, data)
    # link pairs whose collision geoms overlap at home touch by design (a wrist fork around
    # the flange, a base casting around joint 1: MoveIt's "default" collisions): excluded
    for a, b in sorted(_touching_bodies(model, data)):
        spec.add_exclude(bodyname1=a, bodyname2=b)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    w = 2.0 * np.pi * servo_hz
    for i, u in enumerate(info["joint_names"]):
        Mii = float(M[dadr[i], dadr[i]])
        kp, kv = _round_sig(Mii * w * w), _round_sig(2.0 * damping_ratio * Mii * w)
        axis_cls[i].actuator.set_to_position(kp=kp, kv=kv)
        spec.add_actuator(default=axis_cls[i], name=f"act{i + 1}", target=jmap[u],
                          trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          ctrlrange=[float(lo[i]), float(hi[i])],
                          ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE)
    # what the gains were sized for: a cell that adds a payload (a tool, a held part) re-sizes
    # them on the inertia the arm then moves (see retune_servos)
    spec.add_numeric(name="servo_tuning", data=[float(servo_hz), float(damping_ratio)])
    full_q = model.qpos0.copy()
    full_q[qadr] = home
    ctrl = home.copy()
    spec.add_key(name="home", qpos=full_q.tolist(), ctrl=ctrl.tolist())
    # compiled again: MjSpec.attach checks the keyframe against the last compiled sizes (the
    # compile above had no actuators yet)
    spec.compile()
    return spec


def retune_servos(spec: mujoco.MjSpec, prefix: str, q_home: np.ndarray) -> bool:
    """Re-size the position servos ``<prefix>act1..6`` of an arm converted by urdf_to_mjcf
    (its ``<prefix>servo_tuning`` numeric: servo Hz, damping ratio) on the effective joint
    inertia M_ii of the whole model ``spec`` at qpos ``q_home`` (the arm with the tool and the
    part it carries). Returns False (nothing changed) for an arm without that numeric."""
    tuning = spec.numeric(f"{prefix}servo_tuning")
    if tuning is None:
        return False
    hz, zeta = (float(v) for v in tuning.data)
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:] = q_home
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    w = 2.0 * np.pi * hz
    for i in range(1, 7):
        dof = model.jnt_dofadr[model.joint(f"{prefix}joint{i}").id]
        Mii = float(M[dof, dof])
        spec.actuator(f"{prefix}act{i}").set_to_position(kp=_round_sig(Mii * w * w),
                                                           kv=_round_sig(2.0 * zeta * Mii * w))
    return True


def _touching_bodies(model: mujoco.MjModel, data: mujoco.MjData) -> set[tuple[str, str]]:
    """Name pairs of the bodies whose collision geoms penetrate in ``data`` (after
    mj_forward)."""
    out = set()
    for c in data.contact[:data.ncon]:
        if c.dist < 0:
            a, b = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g]))
                    for g in (c.geom1, c.geom2))
            if a and b and a != b:
                out.add(tuple(sorted((a, b))))
    return out


def names_of(path: str | Path, *, base_link: str | None = None, tool_link: str | None = None,
             package_path: str | Path | None = None) -> UrdfMjcfNames:
    """The URDF -> MuJoCo name map ``urdf_to_mjcf`` applies (canonical names)."""
    prep = prepare_urdf(path, base_link, tool_link, package_path, meshes=False)
    _chain, info = parse_chain(prep.path, base_link, prep.tool_link)
    joints = {u: f"joint{i + 1}" for i, u in enumerate(info["joint_names"])}
    bodies = {info["base_link"]: "base"}
    bodies.update({u: f"link{i + 1}" for i, u in enumerate(info["link_names"])})
    return UrdfMjcfNames(joints=joints, bodies=bodies,
                         tool_body=bodies.get(info["tool_link"], info["tool_link"]))


__all__ = ["UrdfMjcfNames", "names_of", "retune_servos", "urdf_to_mjcf"]
