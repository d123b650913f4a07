"""Ortho-parallel arms with a spherical wrist described by their OPW parameters.

The parameters are those of Brandstoetter, Angerer and Hofbaur (2014), "An analytical solution
of the inverse kinematics problem of industrial serial manipulators with an ortho-parallel basis
and a spherical wrist", exactly as opw_kinematics (github.com/Jmeyer1292/opw_kinematics,
Apache-2.0) defines them: lengths ``a1 a2 b c1 c2 c3 c4`` (m), per-joint ``offsets`` (rad) and
``signs`` (+-1). A controller joint value q maps onto the model angle theta = sign q - offset
(and back: q = sign (theta + offset)); with theta the flange pose is

    T = Rz(t1) Tr(a1, b, c1) Ry(t2) Tr(0, 0, c2) Ry(t3) Tr(a2, 0, c3) Rz(t4) Ry(t5) Rz(t6)
        Tr(0, 0, c4)

in the robot's base frame (metres, radians). :class:`OpwArm` is an :class:`~.arm.Arm`: its FK
and its closed-form IK (8 solutions, in opw_kinematics' order) are OPW's own formulas, batched
with numpy; its ``chain`` (modified DH, from :meth:`OpwParameters.urdf_chain` through
``robots.urdf.extract_mdh``) gives the Jacobian and the planner's DH view, and matches the OPW FK
to round-off (tests). :meth:`OpwArm.urdf_text` writes the arm as a URDF (the model a MuJoCo cell
can be generated from).

Scene key (a robot of a scene's ``[robots]`` table given by its OPW parameters: ``opw`` for
both robots, ``r1_opw`` / ``r2_opw`` for one), see :func:`from_table`::

    r1_opw = { a1_mm = 100, a2_mm = -135, b_mm = 0, c1_mm = 615, c2_mm = 705, c3_mm = 755,
            c4_mm = 85, offsets_deg = [0, 0, -90, 0, 0, 0], signs = [1, 1, 1, 1, 1, 1],
            lower_deg = [...], upper_deg = [...], speed_deg_s = [...] }
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..transforms import wrap_angle as _wrap
from .arm import Arm, JointLimits

#: below this |sin(theta5)| theta4 and theta6 are not computed on their own (OPW's threshold):
#: theta4 is taken from the reference (exactly singular) or from OPW's formula, and theta6 from
#: the rotation given theta4 (exact for every theta5)
WRIST_NEAR_SINGULAR = 1e-6
WRIST_SINGULAR_EPS = 1e-12
#: the generated model's forearm and flange end this far (m) beyond the wrist sphere's radius
#: from the wrist centre (no envelope contact, and room for a 5 mm clearance, at any wrist bend)
WRIST_GAP = 0.012
_LENGTHS = ("a1", "a2", "b", "c1", "c2", "c3", "c4")


@dataclass(frozen=True)
class OpwParameters:
    """OPW lengths (m), joint offsets (rad, (6,)) and joint signs (+-1, (6,))."""

    a1: float
    a2: float
    b: float
    c1: float
    c2: float
    c3: float
    c4: float
    offsets: tuple[float, ...] = (0.0,) * 6
    signs: tuple[float, ...] = (1.0,) * 6

    def __post_init__(self) -> None:
        vals = [getattr(self, k) for k in _LENGTHS]
        if not all(np.isfinite(vals)):
            raise ValueError(f"OPW lengths must be finite, got {vals}")
        if len(self.offsets) != 6 or not np.all(np.isfinite(self.offsets)):
            raise ValueError("OPW offsets must be 6 finite angles")
        if len(self.signs) != 6 or any(s not in (1, -1) for s in self.signs):
            raise ValueError("OPW signs must be 6 values of +1 or -1")
        if self.c2 <= 0 or np.hypot(self.a2, self.c3) <= 0:
            raise ValueError("OPW c2 and hypot(a2, c3) must be > 0 (the two arm links)")

    @property
    def offset(self) -> np.ndarray:
        return np.asarray(self.offsets, dtype=float)

    @property
    def sign(self) -> np.ndarray:
        return np.asarray(self.signs, dtype=float)

    def theta(self, q: np.ndarray) -> np.ndarray:
        """Model angles of controller joints q (..., 6): sign q - offset."""
        return np.asarray(q, dtype=float) * self.sign - self.offset

    def joints(self, theta: np.ndarray) -> np.ndarray:
        """Controller joints of model angles theta (..., 6): sign (theta + offset)."""
        return (np.asarray(theta, dtype=float) + self.offset) * self.sign

    def urdf_chain(self):
        """The same arm as a :class:`~.urdf.UrdfChain` (joint frames, axes, tool offset).

        Rotating by theta = s q - o about an axis is rotating by -o (folded into the joint
        origin) then by q about s times the axis.
        """
        from .urdf import UrdfChain

        ey, ez = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
        trans = [(0, 0, 0), (self.a1, self.b, self.c1), (0, 0, self.c2), (self.a2, 0, self.c3),
                 (0, 0, 0), (0, 0, 0)]
        axes = [ez, ey, ey, ez, ey, ez]
        origins = []
        for t, ax, o in zip(trans, axes, self.offsets):
            O = _rot(ax, -o)
            O[:3, 3] = t
            origins.append(O)
        T_tool = np.eye(4)
        T_tool[2, 3] = self.c4
        return UrdfChain(origins=np.array(origins),
                         axes=np.array([s * a for s, a in zip(self.signs, axes)]),
                         T_tool=T_tool)


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """4x4 rotation by angle (rad) about a unit axis (Rodrigues)."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)
    return T


def forward(p: OpwParameters, q: np.ndarray) -> np.ndarray:
    """OPW forward kinematics: controller joints q (..., 6) -> flange poses (..., 4, 4) in the
    base frame (opw_kinematics ``forward``, batched)."""
    t = p.theta(q)
    psi3 = np.arctan2(p.a2, p.c3)
    k = np.hypot(p.a2, p.c3)
    s = np.sin(t)
    c = np.cos(t)
    s1, s2, s4, s5, s6 = s[..., 0], s[..., 1], s[..., 3], s[..., 4], s[..., 5]
    c1, c2, c4, c5, c6 = c[..., 0], c[..., 1], c[..., 3], c[..., 4], c[..., 5]
    t23 = t[..., 1] + t[..., 2]
    s23, c23 = np.sin(t23), np.cos(t23)
    cx1 = p.c2 * s2 + k * np.sin(t23 + psi3) + p.a1
    cz1 = p.c2 * c2 + k * np.cos(t23 + psi3)
    cx0 = cx1 * c1 - p.b * s1
    cy0 = cx1 * s1 + p.b * c1
    cz0 = cz1 + p.c1
    # r_0c = Rz(t1) Ry(t2 + t3), r_ce = Rz(t4) Ry(t5) Rz(t6)
    R0c = np.empty(t.shape[:-1] + (3, 3))
    R0c[..., 0, 0] = c1 * c23
    R0c[..., 0, 1] = -s1
    R0c[..., 0, 2] = c1 * s23
    R0c[..., 1, 0] = s1 * c23
    R0c[..., 1, 1] = c1
    R0c[..., 1, 2] = s1 * s23
    R0c[..., 2, 0] = -s23
    R0c[..., 2, 1] = 0.0
    R0c[..., 2, 2] = c23
    Rce = np.empty_like(R0c)
    Rce[..., 0, 0] = c4 * c5 * c6 - s4 * s6
    Rce[..., 0, 1] = -c4 * c5 * s6 - s4 * c6
    Rce[..., 0, 2] = c4 * s5
    Rce[..., 1, 0] = s4 * c5 * c6 + c4 * s6
    Rce[..., 1, 1] = -s4 * c5 * s6 + c4 * c6
    Rce[..., 1, 2] = s4 * s5
    Rce[..., 2, 0] = -s5 * c6
    Rce[..., 2, 1] = s5 * s6
    Rce[..., 2, 2] = c5
    R = R0c @ Rce
    T = np.zeros(t.shape[:-1] + (4, 4))
    T[..., :3, :3] = R
    T[..., 0, 3] = cx0 + p.c4 * R[..., 0, 2]
    T[..., 1, 3] = cy0 + p.c4 * R[..., 1, 2]
    T[..., 2, 3] = cz0 + p.c4 * R[..., 2, 2]
    T[..., 3, 3] = 1.0
    return T



def inverse(p: OpwParameters, T: np.ndarray, theta4_ref: np.ndarray | float = 0.0
            ) -> tuple[np.ndarray, np.ndarray]:
    """OPW inverse kinematics of flange poses T (..., 4, 4): controller joints q (..., 8, 6) in
    (-pi, pi] and reachable (..., 8), in opw_kinematics' solution order (columns i..viii:
    shoulder/elbow i, ii, iii, iv with the wrist, then the same four with the wrist flipped).

    opw_kinematics returns NaN where a branch does not reach; here ``reachable`` is False
    there (q is then finite but meaningless). At the wrist singularity (theta5 = 0) joint 4 is
    set to ``theta4_ref`` (controller value; opw_kinematics takes 0) and joint 6 takes the rest
    of the rotation.
    """
    T = np.asarray(T, dtype=float)
    lead = T.shape[:-2]
    R = T[..., :3, :3]
    cx = T[..., 0, 3] - p.c4 * R[..., 0, 2]
    cy = T[..., 1, 3] - p.c4 * R[..., 1, 2]
    cz = T[..., 2, 3] - p.c4 * R[..., 2, 2]
    rad2 = cx * cx + cy * cy - p.b * p.b
    ok_sh = rad2 >= -1e-18
    nx1 = np.sqrt(np.maximum(rad2, 0.0)) - p.a1
    tmp1 = np.arctan2(cy, cx)
    tmp2 = np.arctan2(p.b, nx1 + p.a1)
    th1_i = tmp1 - tmp2
    th1_ii = tmp1 + tmp2 - np.pi
    tmp3 = cz - p.c1
    s1_2 = nx1 * nx1 + tmp3 * tmp3
    tmp4 = nx1 + 2.0 * p.a1
    s2_2 = tmp4 * tmp4 + tmp3 * tmp3
    kappa_2 = p.a2 * p.a2 + p.c3 * p.c3
    c2_2 = p.c2 * p.c2
    s1 = np.sqrt(s1_2)
    s2 = np.sqrt(s2_2)
    arg13 = (s1_2 + c2_2 - kappa_2) / (2.0 * s1 * p.c2)
    arg15 = (s2_2 + c2_2 - kappa_2) / (2.0 * s2 * p.c2)
    tmp9 = 2.0 * p.c2 * np.sqrt(kappa_2)
    arg11 = (s1_2 - c2_2 - kappa_2) / tmp9
    arg12 = (s2_2 - c2_2 - kappa_2) / tmp9
    lim = 1.0 + 1e-12
    ok_a = ok_sh & (np.abs(arg13) <= lim) & (np.abs(arg11) <= lim)
    ok_b = ok_sh & (np.abs(arg15) <= lim) & (np.abs(arg12) <= lim)
    with np.errstate(invalid="ignore"):
        tmp13 = np.arccos(np.clip(np.nan_to_num(arg13), -1.0, 1.0))
        tmp15 = np.arccos(np.clip(np.nan_to_num(arg15), -1.0, 1.0))
    tmp11 = np.arccos(np.clip(arg11, -1.0, 1.0))
    tmp12 = np.arccos(np.clip(arg12, -1.0, 1.0))
    tmp14 = np.arctan2(nx1, cz - p.c1)
    tmp16 = np.arctan2(nx1 + 2.0 * p.a1, cz - p.c1)
    tmp10 = np.arctan2(p.a2, p.c3)
    th1 = np.stack([th1_i, th1_i, th1_ii, th1_ii], axis=-1)                   # (..., 4)
    th2 = np.stack([-tmp13 + tmp14, tmp13 + tmp14, -tmp15 - tmp16, tmp15 - tmp16], axis=-1)
    th3 = np.stack([tmp11 - tmp10, -tmp11 - tmp10, tmp12 - tmp10, -tmp12 - tmp10], axis=-1)
    ok4 = np.stack([ok_a, ok_a, ok_b, ok_b], axis=-1)

    # R_ce = Ry(t23)^T Rz(t1)^T R: rows (c23 u - s23 w, v, s23 u + c23 w) with
    # u = c1 R[0] + s1 R[1], v = -s1 R[0] + c1 R[1], w = R[2]
    c1, sn1 = np.cos(th1), np.sin(th1)
    t23 = th2 + th3
    c23, s23 = np.cos(t23), np.sin(t23)

    def col(j):
        r0, r1, r2 = (R[..., i, j][..., None] for i in range(3))
        u = c1 * r0 + sn1 * r1
        return c23 * u - s23 * r2, -sn1 * r0 + c1 * r1, s23 * u + c23 * r2

    e00, e10, e20 = col(0)
    e01, e11, e21 = col(1)
    e02, e12, e22 = col(2)
    m = np.clip(e22, -1.0, 1.0)
    th5 = np.arctan2(np.sqrt(1.0 - m * m), m)
    th4 = np.arctan2(e12, e02)
    th6 = np.arctan2(e21, -e20)
    s5 = np.sin(th5)
    near = s5 < WRIST_NEAR_SINGULAR
    if np.any(near):
        sing = s5 < WRIST_SINGULAR_EPS
        t4ref = np.broadcast_to(p.sign[3] * np.asarray(theta4_ref, dtype=float) - p.offset[3],
                                lead)[..., None]
        th4 = np.where(sing, t4ref, th4)
        # Rz(t4)^T R_ce = Ry(t5) Rz(t6), whose row 1 is (s6, c6, 0) for every t5
        c4, s4 = np.cos(th4), np.sin(th4)
        t6n = np.arctan2(-s4 * e00 + c4 * e10, -s4 * e01 + c4 * e11)
        th6 = np.where(near, t6n, th6)
        th5 = np.where(sing, np.where(m >= 0.0, 0.0, np.pi), th5)

    theta = np.empty(lead + (8, 6))
    for half, (d4, f5, d6) in enumerate(((0.0, 1.0, 0.0), (np.pi, -1.0, -np.pi))):
        sl = slice(4 * half, 4 * half + 4)
        theta[..., sl, 0] = th1
        theta[..., sl, 1] = th2
        theta[..., sl, 2] = th3
        theta[..., sl, 3] = th4 + d4
        theta[..., sl, 4] = f5 * th5
        theta[..., sl, 5] = th6 + d6
    q = _wrap(p.joints(theta))
    reach = np.concatenate([ok4, ok4], axis=-1)
    return q, reach


@dataclass(frozen=True)
class OpwArm(Arm):
    """An :class:`Arm` given by OPW parameters: OPW's FK and closed-form IK."""

    opw: OpwParameters | None = field(default=None)
    ik_method: str = "closed_form"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.opw is None:
            raise ValueError("OpwArm needs its OPW parameters")

    @property
    def ik_description(self) -> str:
        return "closed form, all 8 branches (OPW parameters: ortho-parallel, spherical wrist)"

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Flange pose(s) by OPW's forward kinematics: q (..., 6) rad -> (..., 4, 4), metres."""
        return forward(self.opw, q)

    def _solve(self, T: np.ndarray, free_ref: np.ndarray | float
               ) -> tuple[np.ndarray, np.ndarray]:
        return inverse(self.opw, T, free_ref)

    def urdf_text(self, name: str | None = None, radius: float = 0.06) -> str:
        """The arm as a URDF document: links base_link, link_1..link_6, tool0 (the flange),
        joints joint_1..joint_6 with this arm's axes, limits and speeds. Envelope geometry
        (visual and collision) and inertia, steel density, not the maker's data: links 1-3
        are cylinders of ``radius`` (m) along their OPW lengths, axis by axis (link 1 up the
        column c1, then the shoulder offsets a1, b; link 3 the elbow offset a2, then the
        forearm c3), the wrist a sphere at its centre, link 6 a flange cylinder of 0.6
        ``radius`` out to the flange (c4). So MuJoCo's URDF import can simulate it, and no
        link reaches below the base frame or past the flange."""
        ch = self.opw.urdf_chain()
        name = name or self.name
        lines = [f'<robot name="{name}">',
                 '  <mujoco><compiler discardvisual="false" fusestatic="false"/></mujoco>',
                 '  <link name="base_link"/>']
        parent = "base_link"
        for i in range(6):
            O = ch.origins[i]
            xyz, rpy = O[:3, 3], _rpy(O[:3, :3])
            lo, hi, v = (float(self.limits.lower[i]), float(self.limits.upper[i]),
                         float(self.limits.max_speed[i]))
            lines += [f'  <link name="link_{i + 1}">', *_link_geometry(self._pieces(i, radius)),
                      '  </link>',
                      f'  <joint name="joint_{i + 1}" type="revolute">',
                      f'    <parent link="{parent}"/><child link="link_{i + 1}"/>',
                      f'    <origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/>',
                      f'    <axis xyz="{_fmt(ch.axes[i])}"/>',
                      f'    <limit lower="{lo!r}" upper="{hi!r}" effort="0" velocity="{v!r}"/>',
                      '  </joint>']
            parent = f"link_{i + 1}"
        lines += ['  <link name="tool0"/>', '  <joint name="link_6-tool0" type="fixed">',
                  '    <parent link="link_6"/><child link="tool0"/>',
                  f'    <origin xyz="0 0 {float(self.opw.c4)!r}" rpy="0 0 0"/>', '  </joint>',
                  '</robot>', '']
        return "\n".join(lines)

    def _pieces(self, i: int, radius: float) -> list[tuple]:
        """Link i's envelope in its own frame: ("cylinder", start, end, r) and ("sphere",
        centre, r) pieces (m)."""
        p = self.opw
        if i in (3, 4):  # the wrist: joint 5's origin is joint 4's (a sphere at the centre)
            return [("sphere", np.zeros(3), radius * (0.9 if i == 3 else 1.0))]
        gap = radius + WRIST_GAP  # links 3 and 6 keep this far off the wrist centre
        if i == 5:
            a = min(gap, 0.5 * float(p.c4))
            b = max(float(p.c4), a + 0.2 * radius)
            return [("cylinder", np.array([0.0, 0.0, a]), np.array([0.0, 0.0, b]),
                     0.6 * radius)]
        end = self.opw.urdf_chain().origins[i + 1][:3, 3]
        order = {0: (2, 0, 1), 1: (2, 0, 1), 2: (0, 1, 2)}[i]
        out, at = [], np.zeros(3)
        if i == 0:  # the column stands clear of what the base stands on
            at = np.array([0.0, 0.0, min(WRIST_GAP, 0.25 * float(end[2]))])
        for ax in order:
            if abs(end[ax]) > 1e-9:
                nxt = at.copy()
                nxt[ax] = end[ax]
                out.append(("cylinder", at, nxt, radius))
                at = nxt
        if i == 2 and out:  # the forearm stops short of the wrist sphere (links 4, 5)
            kind, a, b, r = out[-1]
            d = b - a
            L = float(np.linalg.norm(d))
            if L > 2 * gap:
                out[-1] = (kind, a, b - d / L * gap, r)
        return out or [("sphere", np.zeros(3), radius)]


def _link_geometry(pieces: list[tuple]) -> list[str]:
    """URDF <inertial> (all pieces, steel, parallel-axis sum about their common centre of
    mass) and a <visual> and a <collision> per piece (see ``OpwArm._pieces``)."""
    rho = 7850.0
    masses, centres, inertias, xml = [], [], [], []
    for piece in pieces:
        if piece[0] == "sphere":
            _, c, r = piece
            m = float(rho * 4.0 / 3.0 * np.pi * r ** 3)
            masses.append(m)
            centres.append(np.asarray(c, dtype=float))
            inertias.append(np.eye(3) * 0.4 * m * r ** 2)
            origin = f'<origin xyz="{_fmt(c)}" rpy="0 0 0"/>'
            geom = f'<geometry><sphere radius="{float(r)!r}"/></geometry>'
        else:
            _, a, b, r = piece
            d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
            L = float(np.linalg.norm(d))
            z = d / L
            x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
            x = x / np.linalg.norm(x)
            R = np.column_stack([x, np.cross(z, x), z])
            mid = 0.5 * (np.asarray(a, dtype=float) + np.asarray(b, dtype=float))
            m = float(rho * np.pi * r ** 2 * L)
            ia, ic = m * (3 * r ** 2 + L ** 2) / 12.0, 0.5 * m * r ** 2
            masses.append(m)
            centres.append(mid)
            inertias.append(R @ np.diag([ia, ia, ic]) @ R.T)
            origin = f'<origin xyz="{_fmt(mid)}" rpy="{_fmt(_rpy(R))}"/>'
            geom = f'<geometry><cylinder radius="{float(r)!r}" length="{L!r}"/></geometry>'
        xml += [f'    <visual>{origin}{geom}</visual>', f'    <collision>{origin}{geom}</collision>']
    M = float(sum(masses))
    com = sum(m * c for m, c in zip(masses, centres)) / M
    I = np.zeros((3, 3))
    for m, c, Ic in zip(masses, centres, inertias):
        dd = c - com
        I += Ic + m * (dd @ dd * np.eye(3) - np.outer(dd, dd))
    I = [[float(v) for v in row] for row in I]
    inertial = (f'    <inertial><origin xyz="{_fmt(com)}" rpy="0 0 0"/><mass value="{M!r}"/>'
                f'<inertia ixx="{I[0][0]!r}" ixy="{I[0][1]!r}" ixz="{I[0][2]!r}" '
                f'iyy="{I[1][1]!r}" iyz="{I[1][2]!r}" izz="{I[2][2]!r}"/></inertial>')
    return [inertial] + xml


def _fmt(v) -> str:
    return " ".join(repr(float(x) + 0.0) for x in v)


def _rpy(R: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r)) of a rotation matrix."""
    p = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    r = np.arctan2(R[2, 1], R[2, 2])
    y = np.arctan2(R[1, 0], R[0, 0])
    return np.array([r, p, y])


def make_arm(name: str, params: OpwParameters, limits: JointLimits, description: str = ""
             ) -> OpwArm:
    """An :class:`OpwArm`; its DH chain is extracted from the OPW geometry and must match."""
    from .urdf import extract_mdh, fk_difference

    ch = params.urdf_chain()
    dh = extract_mdh(ch)
    rng = np.random.default_rng(7)
    q = rng.uniform(limits.lower, limits.upper, size=(32, 6))
    err = max(fk_difference(ch, dh, q))
    if err > 1e-9:
        raise ValueError(f"internal: the DH chain of OPW robot {name!r} misses its FK by {err}")
    return OpwArm(name=name, chain=dh, limits=limits,
                  description=description or f"OPW robot {name}", opw=params)


# ---------------------------------------------------------------------------------------------
# Parameter sets
# ---------------------------------------------------------------------------------------------
#: opw_kinematics' example parameter sets (include/opw_kinematics/opw_parameters_examples.h,
#: release 0.5.5, Apache-2.0), in metres and radians. opw_kinematics marks all but the IRB2400
#: and the KR6 R700 sixx "UN-TESTED" (their offsets are guesses there).
OPW_EXAMPLES: dict[str, OpwParameters] = {
    "abb_irb2400_10": OpwParameters(0.100, -0.135, 0.000, 0.615, 0.705, 0.755, 0.085,
                                    offsets=(0.0, 0.0, -np.pi / 2, 0.0, 0.0, 0.0)),
    "kuka_kr6_r700_sixx": OpwParameters(0.025, -0.035, 0.000, 0.400, 0.315, 0.365, 0.080,
                                        offsets=(0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0),
                                        signs=(-1, 1, 1, -1, 1, -1)),
    "fanuc_r2000ib_200r": OpwParameters(0.720, -0.225, 0.000, 0.600, 1.075, 1.280, 0.235,
                                        offsets=(0.0, 0.0, -np.pi / 2, 0.0, 0.0, 0.0)),
    "staubli_tx40": OpwParameters(0.000, 0.000, 0.035, 0.320, 0.225, 0.225, 0.065,
                                  offsets=(0.0, 0.0, -np.pi / 2, 0.0, 0.0, 0.0)),
    "abb_irb2600_12_165": OpwParameters(0.150, -0.115, 0.000, 0.445, 0.700, 0.795, 0.085,
                                        offsets=(0.0, 0.0, -np.pi / 2, 0.0, 0.0, 0.0)),
    "abb_irb4600_60_205": OpwParameters(0.175, -0.175, 0.000, 0.495, 0.900, 0.960, 0.135,
                                        offsets=(0.0, 0.0, -np.pi / 2, 0.0, 0.0, 0.0)),
}

#: joint ranges (deg) and speeds (deg/s) of the two bundled OPW robots, from the <limit>s of
#: ros-industrial's support packages: abb_irb2400_support/urdf/irb2400_macro.xacro (Apache-2.0)
#: and kuka_kr6_support/urdf/kr6r700sixx_macro.xacro (kuka_experimental, BSD)
BUNDLED_LIMITS: dict[str, JointLimits] = {
    "abb_irb2400_10": JointLimits(
        lower=np.array([-3.1416, -1.7453, -1.0472, -3.49, -2.0944, -6.9813]),
        upper=np.array([3.1416, 1.9199, 1.1345, 3.49, 2.0944, 6.9813]),
        max_speed=np.array([2.618, 2.618, 2.618, 6.2832, 6.2832, 7.854])),
    "kuka_kr6_r700_sixx": JointLimits.from_deg(
        [(-170, 170), (-190, 45), (-120, 156), (-185, 185), (-120, 120), (-350, 350)],
        [360, 300, 360, 381, 388, 615]),
}


def bundled(key: str, name: str):
    """Factory of a bundled OPW robot (``robots`` registry)."""
    def make() -> OpwArm:
        return make_arm(name, OPW_EXAMPLES[key], BUNDLED_LIMITS[key],
                        description=f"OPW parameters of opw_kinematics' {key} example, limits "
                                    "from the ros-industrial URDF")
    return make


# ---------------------------------------------------------------------------------------------
# Scene table
# ---------------------------------------------------------------------------------------------
#: keys of a scene's ``opw = { ... }`` table
TABLE_KEYS = {f"{k}_mm" for k in _LENGTHS} | {"offsets_deg", "signs", "lower_deg", "upper_deg",
                                               "speed_deg_s"}


def from_table(table: dict[str, Any], where: str, name: str = "opw_robot") -> OpwArm:
    """An :class:`OpwArm` from a scene's ``opw`` table (lengths in mm, angles in deg).

    Required: ``a1_mm a2_mm b_mm c1_mm c2_mm c3_mm c4_mm``, ``lower_deg``, ``upper_deg`` and
    ``speed_deg_s`` (6 each); optional ``offsets_deg`` (default 0) and ``signs`` (default 1).
    ``where`` names the file, line and key for the InputError of a bad value.
    """
    if not isinstance(table, dict):
        raise InputError(f"{where}: opw must be a table of OPW parameters "
                         f"({', '.join(sorted(TABLE_KEYS))})")
    unknown = sorted(set(table) - TABLE_KEYS)
    if unknown:
        raise InputError(f"{where}: unknown opw key(s) {', '.join(unknown)}; valid: "
                         f"{', '.join(sorted(TABLE_KEYS))}")

    def num(key: str, default=None) -> float:
        if key not in table:
            if default is None:
                raise InputError(f"{where}: opw needs {key}")
            return default
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise InputError(f"{where}: opw {key} must be a finite number, got {v!r}")
        return float(v)

    def vec(key: str, default=None) -> np.ndarray:
        if key not in table:
            if default is None:
                raise InputError(f"{where}: opw needs {key} (6 values)")
            return np.asarray(default, dtype=float)
        v = table[key]
        if (not isinstance(v, list) or len(v) != 6
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)
                or not np.all(np.isfinite(v))):
            raise InputError(f"{where}: opw {key} must be 6 finite numbers, got {v!r}")
        return np.asarray(v, dtype=float)

    lengths = {k: num(f"{k}_mm") * 1e-3 for k in _LENGTHS}
    signs = vec("signs", [1] * 6)
    if np.any((signs != 1) & (signs != -1)):
        raise InputError(f"{where}: opw signs must be +1 or -1 each, got {signs.tolist()}")
    lower, upper = np.deg2rad(vec("lower_deg")), np.deg2rad(vec("upper_deg"))
    speed = np.deg2rad(vec("speed_deg_s"))
    if np.any(lower >= upper):
        raise InputError(f"{where}: opw lower_deg must be below upper_deg for every joint")
    if np.any(speed <= 0):
        raise InputError(f"{where}: opw speed_deg_s must be > 0 for every joint")
    try:
        params = OpwParameters(**lengths, offsets=tuple(np.deg2rad(vec("offsets_deg", [0] * 6))),
                               signs=tuple(float(s) for s in signs))
    except ValueError as exc:
        raise InputError(f"{where}: {exc}") from exc
    return make_arm(name, params, JointLimits(lower=lower, upper=upper, max_speed=speed),
                    description=f"OPW parameters ({where})")


__all__ = ["OPW_EXAMPLES", "OpwArm", "OpwParameters", "forward", "from_table", "inverse",
           "make_arm"]
