"""Kinematic chains of real arms for the IK tests, written out as URDFs (links without geometry).

Joint origins, axes, limits and the tool0 frame are copied from the ros-industrial support
packages' xacro macros (the serial chain only, no meshes):

* ``fanuc_m10ia``: ros-industrial/fanuc, fanuc_m10ia_support/urdf/m10ia_macro.xacro (BSD-3)
* ``motoman_gp7``: ros-industrial/motoman, motoman_gp7_support/urdf/gp7_macro.xacro (BSD-3)
* ``abb_irb2400``: ros-industrial/abb, abb_irb2400_support/urdf/irb2400_macro.xacro (Apache-2.0)
* ``kuka_kr6r700sixx``: ros-industrial/kuka_experimental,
  kuka_kr6_support/urdf/kr6r700sixx_macro.xacro (BSD-3)

The Fanuc and Motoman joint 3 turns against joint 2 (axis 0 -1 0 after 0 1 0).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

PI = np.pi
# (joint name, origin xyz (m), axis, lower, upper (rad), velocity (rad/s)); tool0 (xyz, rpy)
ARMS: dict[str, tuple[list, tuple]] = {
    "fanuc_m10ia": ([
        ("joint_1", (0, 0, 0.450), (0, 0, 1), -3.14, 3.14, 3.67),
        ("joint_2", (0.150, 0, 0), (0, 1, 0), -1.57, 2.79, 3.32),
        ("joint_3", (0, 0, 0.600), (0, -1, 0), -3.14, 4.61, 3.67),
        ("joint_4", (0, 0, 0.200), (-1, 0, 0), -3.31, 3.31, 6.98),
        ("joint_5", (0.640, 0, 0), (0, -1, 0), -3.31, 3.31, 6.98),
        ("joint_6", (0.100, 0, 0), (-1, 0, 0), -6.28, 6.28, 10.47)],
        ((0, 0, 0), (PI, -PI / 2, 0))),
    "motoman_gp7": ([
        ("joint_1_s", (0, 0, 0.330), (0, 0, 1), -2.9670, 2.9670, 6.5448),
        ("joint_2_l", (0.040, 0, 0), (0, 1, 0), -1.1344, 2.5307, 5.4977),
        ("joint_3_u", (0, 0, 0.445), (0, -1, 0), -1.2217, 3.3161, 7.1558),
        ("joint_4_r", (0.440, 0, 0.040), (-1, 0, 0), -3.3161, 3.3161, 9.5993),
        ("joint_5_b", (0, 0, 0), (0, -1, 0), -2.3561, 2.3561, 9.5993),
        ("joint_6_t", (0, 0, 0), (-1, 0, 0), -6.2944, 6.2944, 17.4845)],
        ((0.080, 0, 0), (3.1415926, -1.570796, 0))),
    "abb_irb2400": ([
        ("joint_1", (0, 0, 0), (0, 0, 1), -3.1416, 3.1416, 2.618),
        ("joint_2", (0.1, 0, 0.615), (0, 1, 0), -1.7453, 1.9199, 2.618),
        ("joint_3", (0, 0, 0.705), (0, 1, 0), -1.0472, 1.1345, 2.618),
        ("joint_4", (0.258, 0, 0.135), (1, 0, 0), -3.49, 3.49, 6.2832),
        ("joint_5", (0.497, 0, 0), (0, 1, 0), -2.0944, 2.0944, 6.2832),
        ("joint_6", (0.085, 0, 0), (1, 0, 0), -6.9813, 6.9813, 7.854)],
        ((0, 0, 0), (0, 1.57079632679, 0))),
    "kuka_kr6r700sixx": ([
        ("joint_a1", (0, 0, 0.4), (0, 0, -1), np.radians(-170), np.radians(170), np.radians(360)),
        ("joint_a2", (0.025, 0, 0), (0, 1, 0), np.radians(-190), np.radians(45), np.radians(300)),
        ("joint_a3", (0.315, 0, 0), (0, 1, 0), np.radians(-120), np.radians(156), np.radians(360)),
        ("joint_a4", (0, 0, 0.035), (-1, 0, 0), np.radians(-185), np.radians(185), np.radians(381)),
        ("joint_a5", (0.365, 0, 0), (0, 1, 0), np.radians(-120), np.radians(120), np.radians(388)),
        ("joint_a6", (0.080, 0, 0), (-1, 0, 0), np.radians(-350), np.radians(350), np.radians(615))],
        ((0, 0, 0), (0, PI / 2, 0))),
}


def _v(x) -> str:
    return " ".join(repr(float(v)) for v in x)


def urdf_text(name: str) -> str:
    joints, (txyz, trpy) = ARMS[name]
    out = [f'<robot name="{name}">', '<link name="base_link"/>']
    parent = "base_link"
    for i, (jn, xyz, axis, lo, hi, vel) in enumerate(joints, 1):
        out += [f'<link name="link_{i}"/>',
                f'<joint name="{jn}" type="revolute"><parent link="{parent}"/>'
                f'<child link="link_{i}"/><origin xyz="{_v(xyz)}" rpy="0 0 0"/>'
                f'<axis xyz="{_v(axis)}"/><limit lower="{float(lo)!r}" upper="{float(hi)!r}" '
                f'effort="0" velocity="{float(vel)!r}"/></joint>']
        parent = f"link_{i}"
    out += ['<link name="tool0"/>',
            f'<joint name="link_6-tool0" type="fixed"><parent link="link_6"/>'
            f'<child link="tool0"/><origin xyz="{_v(txyz)}" rpy="{_v(trpy)}"/></joint>',
            "</robot>"]
    return "\n".join(out)


def write_urdf(name: str, folder: Path) -> Path:
    path = Path(folder) / f"{name}.urdf"
    path.write_text(urdf_text(name))
    return path
