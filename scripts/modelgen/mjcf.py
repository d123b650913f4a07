"""MJCF text in the MuJoCo Menagerie layout, from a model's numbers.

A model file is :func:`model_xml`: the header, ``<compiler>``/``<option>``, ``<default>`` (the
model class, one :class:`ServoClass` per joint group, the ``visual`` and ``collision`` geom
classes), ``<asset>`` materials, ``<worldbody>`` written from a :class:`Body` tree, ``<contact>``
excludes, ``<position>`` actuators and an optional keyframe. :func:`scene_xml` is the scene.xml
that includes it. Element helpers (:func:`geom_xml`, :func:`link_inertial`, :func:`joint_xml`,
:func:`site_xml`) return one line without indentation; the body tree indents them.
Lengths in metres, angles in radians, masses in kg.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from .fmt import fmt, fvec, gfmt, gvec
from .frames import mat2quat
from .prims import Prim, composite_inertia, visual_prims
from .readme import markdown_table

#: the skybox, the checker floor texture and its material of every generated scene.xml
SKY_AND_FLOOR_ASSETS = """  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512"
      height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"
      reflectance="0.2"/>
  </asset>"""


# -- elements -----------------------------------------------------------------------------------
def pose_attrs(T: np.ndarray) -> str:
    """``pos="..."`` and, unless the rotation is the identity, ``quat="..."`` of a 4x4 pose."""
    q = mat2quat(T[:3, :3])
    attrs = f'pos="{fvec(T[:3, 3])}"'
    if not np.allclose(q, [1, 0, 0, 0], atol=1e-15):
        attrs += f' quat="{fvec(q)}"'
    return attrs


def geom_xml(p: Prim, cls: str) -> str:
    """A ``<geom>`` of class ``cls`` ("visual": named ``<name>_visual``, with the material;
    "collision": the bare shape). Shapes are rounded to 1e-9 m."""
    name = ""
    if p.name is not None:
        name = f'name="{p.name}{"_visual" if cls == "visual" else ""}" '
    mat = f' material="{p.material}"' if cls == "visual" else ""
    if p.kind == "box":
        return (f'<geom {name}class="{cls}" type="box" pos="{fvec(p.a, 9)}" '
                f'size="{fvec(p.half, 9)}"{mat}/>')
    return (f'<geom {name}class="{cls}" type="{p.kind}" '
            f'fromto="{fvec(p.a, 9)} {fvec(p.b, 9)}" size="{fmt(p.radius)}"{mat}/>')


def geom_pairs(prims: Sequence[Prim], visual: Sequence[Prim] | None = None) -> list[str]:
    """Each collision primitive after its visual twin (``visual``, default: the same shape:
    the fixed bases, whose only flush faces stand on the floor, and the positioners)."""
    out = []
    for p, v in zip(prims, prims if visual is None else visual):
        out += [geom_xml(v, "visual"), geom_xml(p, "collision")]
    return out


def link_geoms(prims: Sequence[Prim]) -> list[str]:
    """One link's geoms: each collision primitive after its visual twin (prims.visual_prims:
    box faces flush with a cylinder cap pulled back)."""
    return geom_pairs(prims, visual_prims(prims))


def link_inertial(prims: Sequence[Prim], mass: float) -> str:
    """<inertial> of a uniform-density link made of ``prims`` with total ``mass`` (kg)."""
    com, inertia = composite_inertia(prims, mass)
    I = inertia
    full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    return f'<inertial pos="{gvec(com)}" mass="{gfmt(mass)}" fullinertia="{gvec(full)}"/>'


def diag_inertial(pos: Sequence[float], mass: float, diag: Sequence[float]) -> str:
    """<inertial> with principal axes along the body frame (``diag`` kg m^2 about ``pos``)."""
    return f'<inertial pos="{fvec(pos)}" mass="{fmt(mass)}" diaginertia="{gvec(diag)}"/>'


def joint_xml(name: str, cls: str, lower: float, upper: float, note: str = "") -> str:
    """A hinge ``<joint>`` of class ``cls`` with its range (rad), commented in degrees after
    ``note``."""
    return (f'<joint name="{name}" class="{cls}" range="{fmt(lower)} {fmt(upper)}"/>'
            f"  <!-- {note}{np.rad2deg(lower):g} .. {np.rad2deg(upper):g} deg -->")


def site_xml(name: str, T: np.ndarray, size: float | None = None, rgba: str | None = None
             ) -> str:
    """A ``<site>`` at the 4x4 pose ``T`` in its body (size and colour from the class unless
    given)."""
    extra = "" if size is None else f' size="{fmt(size)}"'
    extra += "" if rgba is None else f' rgba="{rgba}"'
    return f'<site name="{name}" {pose_attrs(T)}{extra}/>'


# -- the body tree ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Body:
    """A ``<body>``: ``items`` are its element lines (no indentation) and child bodies, in file
    order; ``pose`` (4x4, in the parent) None writes no pos/quat."""

    name: str
    items: tuple[str | Body, ...] = ()
    pose: np.ndarray | None = None
    gravcomp: bool = True
    childclass: str | None = None

    def lines(self, indent: str) -> list[str]:
        """The body's lines, its opening tag at ``indent``."""
        attrs = f'name="{self.name}"'
        if self.childclass is not None:
            attrs += f' childclass="{self.childclass}"'
        if self.pose is not None:
            attrs += f" {pose_attrs(self.pose)}"
        if self.gravcomp:
            attrs += ' gravcomp="1"'
        out = [f"{indent}<body {attrs}>"]
        for item in self.items:
            out += item.lines(indent + "  ") if isinstance(item, Body) else [indent + "  " + item]
        return out + [f"{indent}</body>"]


def link_body(name: str, pose: np.ndarray | None, prims: Sequence[Prim], mass: float,
              joint: str, extra: Sequence[str | Body] = ()) -> Body:
    """A moving link: its uniform-density inertial, its ``joint`` line, its geoms
    (:func:`link_geoms`), then ``extra`` (sites, comments, child bodies)."""
    return Body(name, (link_inertial(prims, mass), joint, *link_geoms(prims), *extra), pose)


def chain(links: Sequence[tuple[str | None, Body]]) -> list[str | Body]:
    """A serial chain as the items of its parent: each (comment line or None, body), the next
    link nested at the end of the previous one."""
    items: list[str | Body] = []
    for comment, body in reversed(links):
        body = replace(body, items=body.items + tuple(items))
        items = ([] if comment is None else [comment]) + [body]
    return items


# -- sections -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class ServoClass:
    """A default class shared by a joint group and its ``<position>`` servo."""

    name: str
    joints: tuple[int, ...]  # 1-based joint numbers
    armature: float          # kg m^2 (reflected rotor inertia)
    damping: float           # N m s/rad
    torque: float            # N m, actuatorfrcrange +-torque
    kp: float                # N m/rad
    kv: float                # N m s/rad


def class_of_joint(classes: Sequence[ServoClass], i: int) -> str:
    """The name of the servo class holding joint ``i`` (1-based)."""
    for c in classes:
        if i in c.joints:
            return c.name
    raise ValueError(f"joint {i} has no servo class (classes: {[c.name for c in classes]})")


def comment_block(lines: Sequence[str], indent: str = "  ") -> list[str]:
    """A multi-line XML comment, continuation lines aligned after ``<!-- ``."""
    out = [f"{indent}<!-- {lines[0]}"] + [f"{indent}     {line}" for line in lines[1:]]
    out[-1] += " -->"
    return out


def _defaults(model: str, classes: Sequence[ServoClass], servo_note: str) -> list[str]:
    L = ["  <default>", f'    <default class="{model}">',
         '      <geom contype="0" conaffinity="0"/>',
         "      <!-- gravity is compensated by the controller's model feed-forward (gravcomp on",
         "           the links), routed through the actuators so the torque limits apply to it -->",
         '      <joint axis="0 0 1" actuatorgravcomp="true"/>']
    for c in classes:
        L += [f'      <default class="{c.name}">',
              f"        <!-- joints {', '.join(map(str, c.joints))}: {servo_note} -->",
              f'        <joint armature="{fmt(c.armature)}" damping="{fmt(c.damping)}" '
              f'actuatorfrcrange="{fmt(-c.torque)} {fmt(c.torque)}"/>',
              f'        <position kp="{fmt(c.kp)}" kv="{fmt(c.kv)}"/>',
              "      </default>"]
    return L + ['      <default class="visual">',
                '        <geom contype="0" conaffinity="0" group="2"/>', "      </default>",
                '      <default class="collision">',
                '        <geom contype="1" conaffinity="1" group="3"/>', "      </default>",
                '      <site size="0.01" rgba="1 0 0 1" group="4"/>', "    </default>",
                "  </default>", ""]


def _section(tag: str, lines: Sequence[str]) -> list[str]:
    return [f"  <{tag}>", *(f"    {line}" for line in lines), f"  </{tag}>"]


def model_xml(*, header: str, model: str, description: Sequence[str],
              classes: Sequence[ServoClass], servo_note: str, materials: Mapping[str, str],
              base: Body, excludes: Sequence[tuple[str, str]],
              actuators: Sequence[tuple[int, str, float, float]],
              keyframe: tuple[str, str, np.ndarray] | None = None) -> str:
    """A Menagerie-style model file.

    ``description``: the lines of the comment under ``<mujoco>`` (frames, units);
    ``servo_note``: where the servo numbers come from (commented in each class);
    ``materials``: name -> "r g b a"; ``base``: the world's one body (the tree under it);
    ``excludes``: body pairs that never collide; ``actuators``: (i, class, ctrl lower, ctrl
    upper) of the ``act<i>`` position servo on ``joint<i>``; ``keyframe``: (name, comment, q)
    with qpos = ctrl = q.
    """
    L = [f"<!-- {header} -->", f'<mujoco model="{model}">', *comment_block(description),
         '  <compiler angle="radian" autolimits="true"/>', '  <option integrator="implicitfast"/>',
         "", *_defaults(model, classes, servo_note)]
    L += _section("asset", [f'<material name="{n}" rgba="{rgba}"/>'
                            for n, rgba in materials.items()]) + [""]
    L += ["  <worldbody>", *base.lines("    "), "  </worldbody>", ""]
    L += _section("contact", [f'<exclude body1="{a}" body2="{b}"/>' for a, b in excludes]) + [""]
    L += _section("actuator", [f'<position name="act{i}" joint="joint{i}" class="{cls}" '
                               f'ctrlrange="{fmt(lo)} {fmt(hi)}"/>'
                               for i, cls, lo, hi in actuators])
    if keyframe is not None:
        name, comment, q = keyframe
        L += [""] + _section("keyframe", [f"<!-- {comment} -->",
                                          f'<key name="{name}" qpos="{fvec(q)}" '
                                          f'ctrl="{fvec(q)}"/>'])
    return "\n".join(L + ["</mujoco>"]) + "\n"


def chain_excludes(names: Sequence[str]) -> list[tuple[str, str]]:
    """The neighbouring pairs of a serial chain of body names."""
    return list(zip(names[:-1], names[1:]))


def scene_xml(*, header: str, model: str, floor: str, camera: str, light_pos: str = "0 0 4",
              statistic: str | None = None, haze: str | None = None) -> str:
    """A Menagerie-style scene.xml: includes ``<model>.xml`` and adds the sky, the checker
    floor (the ``floor`` geom line), a directional light at ``light_pos`` and a camera;
    ``statistic`` and ``haze`` are the attributes of those optional elements."""
    L = [f"<!-- {header} -->", f'<mujoco model="{model} scene">',
         f'  <include file="{model}.xml"/>', ""]
    if statistic is not None:
        L += [f"  <statistic {statistic}/>", ""]
    L += ["  <visual>",
          '    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>']
    if haze is not None:
        L.append(f'    <rgba haze="{haze}"/>')
    L += ['    <global azimuth="150" elevation="-20"/>', "  </visual>", "",
          SKY_AND_FLOOR_ASSETS, "", "  <worldbody>",
          f'    <light pos="{light_pos}" dir="0 0 -1" directional="true"/>',
          f"    {floor}", f"    {camera}", "  </worldbody>", "</mujoco>"]
    return "\n".join(L) + "\n"


def servo_table(classes: Sequence[ServoClass]) -> str:
    """The README's Markdown table of the servo classes."""
    return markdown_table(
        ("class", "joints", "armature kg m^2", "damping N m s/rad", "torque N m", "kp N m/rad",
         "kv N m s/rad"),
        [(c.name, ", ".join(map(str, c.joints)), c.armature, c.damping, c.torque, c.kp, c.kv)
         for c in classes])
