"""URDF text of a serial robot made of :class:`~.prims.Prim` shapes.

:func:`robot_xml` writes the materials, then each link after the joint that carries it. Link
frames, joint origins and inertias are in metres, radians, kg and kg m^2.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .fmt import fmt, fvec, gfmt, gvec
from .frames import rpy, z_to
from .prims import Prim, composite_inertia, visual_prims

#: keeps the visual geoms and every link as its own body in MuJoCo's URDF import
MUJOCO_EXT = '<mujoco><compiler discardvisual="false" fusestatic="false"/></mujoco>'


def origin_xml(T: np.ndarray, digits: int | None = None) -> str:
    """<origin> of a 4x4 transform; ``digits`` rounds xyz (shapes only, never kinematics)."""
    return f'<origin xyz="{fvec(T[:3, 3], digits)}" rpy="{fvec(rpy(T[:3, :3]))}"/>'


def geometry_xml(p: Prim) -> tuple[str, str]:
    """(<origin>, <geometry>) of a primitive in its link frame (boxes and cylinders only)."""
    if p.kind == "box":
        T = np.eye(4)
        T[:3, 3] = p.a
        size = fvec(2 * np.array(p.half), 9)
        return origin_xml(T, 9), f'<geometry><box size="{size}"/></geometry>'
    if p.kind != "cylinder":
        raise ValueError(f"URDF has no {p.kind} primitive")
    a, b = np.array(p.a), np.array(p.b)
    T = np.eye(4)
    T[:3, :3] = z_to(b - a)
    T[:3, 3] = (a + b) / 2
    length = float(np.linalg.norm(b - a))
    return origin_xml(T, 9), (f'<geometry><cylinder radius="{fmt(p.radius)}" '
                              f'length="{fmt(round(length, 9))}"/></geometry>')


def inertial_xml(com: np.ndarray, mass: float, inertia: np.ndarray, indent: str) -> list[str]:
    """<inertial> lines: centre of mass (3,) m, mass kg, inertia (3, 3) about the centre."""
    I = inertia
    return [f"{indent}<inertial>",
            f'{indent}  <origin xyz="{gvec(com)}" rpy="0 0 0"/>',
            f'{indent}  <mass value="{gfmt(mass)}"/>',
            f'{indent}  <inertia ixx="{gfmt(I[0, 0])}" ixy="{gfmt(I[0, 1])}" '
            f'ixz="{gfmt(I[0, 2])}" iyy="{gfmt(I[1, 1])}" iyz="{gfmt(I[1, 2])}" '
            f'izz="{gfmt(I[2, 2])}"/>',
            f"{indent}</inertial>"]


@dataclass(frozen=True)
class Link:
    """A URDF link: its shapes (visual twins and collisions), uniform-density mass."""

    name: str
    prims: list[Prim]
    mass: float | None = None           # None: no <inertial> (the fixed root)
    com: np.ndarray | None = None       # published centre of mass (else from the prims)


@dataclass(frozen=True)
class Joint:
    """A URDF joint; ``origin`` is the child link frame in the parent's at q = 0."""

    name: str
    parent: str
    child: str
    origin: np.ndarray                  # 4x4, parent link frame -> child link frame at q = 0
    kind: str = "revolute"
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0
    velocity: float = 0.0
    damping: float | None = None
    comment: str = ""


def link_xml(link: Link) -> list[str]:
    """A <link>: inertial, visual twins (prims.visual_prims), collisions."""
    L = [f'  <link name="{link.name}">']
    if link.mass is not None:
        com, inertia = composite_inertia(link.prims, link.mass)
        if link.com is not None:
            com = np.asarray(link.com, dtype=float)
        L += inertial_xml(com, link.mass, inertia, "    ")
    # visual twins: a box face flush with a cylinder cap pulled back (prims.VISUAL_INSET),
    # so the two do not z-fight in renders; the collision geometry keeps the flush faces
    for p in visual_prims(link.prims):
        org, geo = geometry_xml(p)
        vname = f' name="{p.name}_visual"' if p.name else ""
        L += [f"    <visual{vname}>", f"      {org}", f"      {geo}",
              f'      <material name="{p.material}"/>', "    </visual>"]
    for p in link.prims:
        org, geo = geometry_xml(p)
        cname = f' name="{p.name}"' if p.name else ""
        L += [f"    <collision{cname}>", f"      {org}", f"      {geo}", "    </collision>"]
    L.append("  </link>")
    return L


def joint_xml(j: Joint) -> list[str]:
    """A <joint> (revolute about its z axis, or fixed), its comment line first."""
    L = []
    if j.comment:
        L.append(f"  <!-- {j.comment} -->")
    L += [f'  <joint name="{j.name}" type="{j.kind}">',
          f'    <parent link="{j.parent}"/>',
          f'    <child link="{j.child}"/>',
          f"    {origin_xml(j.origin)}"]
    if j.kind == "revolute":
        L += ['    <axis xyz="0 0 1"/>',
              f'    <limit lower="{fmt(j.lower)}" upper="{fmt(j.upper)}" effort="{fmt(j.effort)}" '
              f'velocity="{fmt(j.velocity)}"/>']
        if j.damping is not None:
            L.append(f'    <dynamics damping="{fmt(j.damping)}" friction="0"/>')
    L.append("  </joint>")
    return L


def robot_xml(generated_by: str, name: str, header: Sequence[str],
              materials: Mapping[str, str], links: Sequence[Link],
              joints: Sequence[Joint]) -> str:
    """The URDF file: ``generated_by`` and the ``header`` lines as comments, the MuJoCo
    extension, ``materials`` (name -> "r g b a"), then each link after its joint."""
    L = ['<?xml version="1.0"?>', f"<!-- {generated_by} -->"]
    L += [f"<!-- {line} -->" if line else "<!-- -->" for line in header]
    L.append(f'<robot name="{name}">')
    L.append(f"  {MUJOCO_EXT}")
    for mat, rgba in materials.items():
        L.append(f'  <material name="{mat}"><color rgba="{rgba}"/></material>')
    by_child = {j.child: j for j in joints}
    for link in links:
        if link.name in by_child:
            L += joint_xml(by_child[link.name])
        L += link_xml(link)
    L.append("</robot>")
    return "\n".join(L) + "\n"
