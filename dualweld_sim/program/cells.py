"""What a robot program needs of each cell kind: its mechanical units, tools and work object,
and the kinematics to turn planned joints into targets and targets back into joints.

One adapter per cell kind, registered by the cell's name (``[scene] cell``); built from the
run's ``plan.json`` (``kinematics`` entry, written at run time by :func:`run_info`), so
``export`` and ``program check`` need nothing but the run folder. Only robot models are
imported here, never a concrete cell. Frames: the torch robot's base is the world frame;
metres, radians.

* ``two_robot`` (``zhang2012``): ROB_1 holds the torch, ROB_2 grips the part; the work object
  is the cell's ``work_frame`` u, held by ROB_2 (ROB_2's TCP is u: its tool is T_E2_u).
* ``robot_positioner`` (``my2019_positioner``): the robot and a positioner STN1 of one or two
  axes; the work object is the table frame W on the positioner's last link.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import transforms as tf
from ..errors import InputError
from ..kinematics import dls
from .conf import branch_bits


def _arr(x) -> np.ndarray:
    return np.asarray(x, dtype=float)


@dataclass(frozen=True)
class TwoRobotKinematics:
    """ROB_1 (torch, joints 0..5) and ROB_2 (part, joints 6..11): each its own arm (the
    scene may name two different robots)."""

    arm1: Any
    arm2: Any
    T_R1_R2: np.ndarray
    torch_tool: np.ndarray     # T_E1_T1: torch tip in ROB_1's flange
    carrier_tool: np.ndarray   # T_E2_u: the work frame u in ROB_2's flange (ROB_2's TCP)

    kind = "two_robot"
    carrier = "robot"
    n_axes = 0

    @property
    def chain(self):
        """ROB_1's (the torch robot's) DH chain."""
        return self.arm1.chain

    @property
    def chain2(self):
        """ROB_2's (the part robot's) DH chain."""
        return self.arm2.chain

    @property
    def wobj_uframe(self) -> np.ndarray:
        """The work object's user frame in ROB_2's flange (tool0)."""
        return self.carrier_tool

    def carrier_pose(self, q: np.ndarray) -> np.ndarray:
        """ROB_2's TCP (the work frame u) in ROB_2's base, q (..., 12) -> (..., 4, 4)."""
        return self.arm2.fk(q[..., 6:12]) @ self.carrier_tool

    def wobj_world(self, q: np.ndarray) -> np.ndarray:
        """The work object in ROB_1's base (the world), q (..., 12)."""
        return self.T_R1_R2 @ self.carrier_pose(q)

    def torch_in_wobj(self, q: np.ndarray) -> np.ndarray:
        """The torch tip in the work object, q (..., 12) -> (..., 4, 4)."""
        return tf.inv(self.wobj_world(q)) @ self.arm1.fk(q[..., :6]) @ self.torch_tool

    def torch_joints(self, q: np.ndarray) -> np.ndarray:
        return q[..., :6]

    def carrier_joints(self, q: np.ndarray) -> np.ndarray:
        return q[..., 6:12]

    @staticmethod
    def ik_on_branch(arm: Any, T_flange: np.ndarray, bits: tuple[int, int, int],
                     q_prev: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joints (N, 6) of ``arm`` on the closed-form branch whose configuration bits are ``bits`` for
        flange poses (N, 4, 4), continuous from q_prev (6,) (the nearest 2 pi twins, unwrapped
        along the move); and (N,) True where that branch reaches the pose."""
        q, reach = arm.ik_branches(T_flange, float(q_prev[3]))   # (N, 8, 6), (N, 8)
        # the closed form's branch index is one sign choice each of shoulder, elbow and wrist:
        # the branch with the named bits at the move's end is that branch along the move
        # (its bits are checked at the end and at every 25th sample)
        probe = np.unique(np.concatenate([np.arange(0, len(q), 25), [len(q) - 1]]))
        b = branch_bits(arm.chain, q[probe])                          # (P, 8, 3)
        match = np.all(b == np.asarray(bits), axis=-1) & reach[probe]
        k = int(np.argmax(match[-1]))
        ok = reach[:, k].copy()
        ok[probe] &= match[:, k]
        sel = q[:, k].copy()
        # a sample that the branch does not reach holds the previous sample's joints
        for i in np.flatnonzero(~ok):
            sel[i] = sel[i - 1] if i else q_prev
        sel = np.unwrap(np.concatenate([q_prev[None], sel]), axis=0)[1:]
        return sel, ok

    def solve_carrier(self, T_c: np.ndarray, bits, q_prev: np.ndarray):
        """ROB_2's joints (N, 6) for its TCP poses T_c (N, 4, 4) in its base."""
        return self.ik_on_branch(self.arm2, T_c @ tf.inv(self.carrier_tool), bits, q_prev)

    def solve_torch(self, T_rel: np.ndarray, q_carrier: np.ndarray, bits, q_prev: np.ndarray):
        """ROB_1's joints (N, 6) that put the torch tip at T_rel (N, 4, 4) in the work object,
        ROB_2 at q_carrier (N, 6)."""
        W = self.T_R1_R2 @ self.arm2.fk(q_carrier) @ self.carrier_tool
        return self.ik_on_branch(self.arm1, W @ T_rel @ tf.inv(self.torch_tool), bits, q_prev)


@dataclass(frozen=True)
class PositionerKinematics:
    """The robot (joints 0..5, its chain ends at the torch tip) and STN1 (joints 6..)."""

    cell: Any                  # robots.fdv8.RedundantCell
    torch_tool: np.ndarray     # the torch tip in the J6 frame at the wrist centre (tool0)

    kind = "robot_positioner"
    carrier = "axes"

    @property
    def chain(self):
        """The robot's DH chain for its configuration data: an arm robot's own (ending at its
        flange, tool0), the FD-V8's (ending at the torch tip)."""
        arm = getattr(self.cell.robot, "arm", None)
        return self.cell.robot.chain if arm is None else arm.chain

    @property
    def n_axes(self) -> int:
        return self.cell.positioner.n

    @property
    def wobj_uframe(self) -> np.ndarray:
        """The work object's user frame (W) in the positioner's last link (its DH flange)."""
        return np.asarray(self.cell.positioner.chain.T_flange, dtype=float)

    @property
    def positioner_base(self) -> np.ndarray:
        """STN1's base (P0) in the robot's base."""
        return np.asarray(self.cell.positioner.chain.T_base, dtype=float)

    def carrier_pose(self, q: np.ndarray) -> None:
        return None

    def wobj_world(self, q: np.ndarray) -> np.ndarray:
        return self.cell.positioner.chain.fk(q[..., 6:])

    def torch_in_wobj(self, q: np.ndarray) -> np.ndarray:
        return tf.inv(self.wobj_world(q)) @ self.cell.robot.chain.fk(q[..., :6])

    def torch_joints(self, q: np.ndarray) -> np.ndarray:
        return q[..., :6]

    def carrier_joints(self, q: np.ndarray) -> np.ndarray:
        return q[..., 6:]

    def solve_torch(self, T_rel: np.ndarray, q_axes: np.ndarray, bits, q_prev: np.ndarray):
        """Robot joints (N, 6) for torch poses T_rel (N, 4, 4) in W along one move, STN1 at
        q_axes (N, k): the move's end by damped least squares from the previous joints, then
        every sample by Newton steps from the joints interpolated between the two (the robot
        stays on its configuration inside a move, as a controller's does); (N,) True where a
        sample converged, on ``bits``, without a jump from its neighbour."""
        chain = self.cell.robot.chain
        lo, hi = self.cell.robot.lower - 1.0, self.cell.robot.upper + 1.0
        T = self.cell.positioner.chain.fk(q_axes) @ T_rel
        prev = np.asarray(q_prev, dtype=float)

        def fk_jac(qq: np.ndarray):
            return chain.fk(qq), chain.jacobian(qq)

        end = dls.solve(fk_jac, T[-1], lo, hi, prev[None], tol=1e-11)
        q_end = end.q[0]
        f = (np.arange(1, len(T) + 1) / len(T))[:, None]
        q = prev + f * (q_end - prev)
        err = np.full(len(T), np.inf)
        for _ in range(12):
            F, Jc = fk_jac(q)
            e = dls.pose_error(F, T)
            err = np.maximum(np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1))
            if err.max() < 1e-11:
                break
            JT = np.swapaxes(Jc, -1, -2)
            A = JT @ Jc + 1e-12 * np.eye(6)
            q = q + np.linalg.solve(A, (JT @ e[..., None]))[..., 0]
        steps = np.abs(np.diff(np.concatenate([prev[None], q]), axis=0)).max(axis=1)
        ok = (err < 1e-9) & (steps < 0.2) & bool(end.converged[0])
        ok &= np.all(branch_bits(chain, q) == np.asarray(bits), axis=-1)
        return q, ok


def _source(src: dict):
    """The RobotSource plan.json records (see :func:`_source_info`)."""
    from ..robots.source import RobotSource

    if "opw" in src:
        return RobotSource.from_opw(src["opw"], src.get("where", "plan.json"), src["name"])
    if "urdf" not in src:
        return RobotSource(name=src["name"])
    return RobotSource(urdf=Path(src["urdf"]), base_link=src.get("base_link"),
                       tool_link=src.get("tool_link"),
                       package_path=Path(src["package_path"]) if src.get("package_path")
                       else None)


def _two_robot(d: dict) -> TwoRobotKinematics:
    def arm(src: dict):
        return _source(src).load()

    return TwoRobotKinematics(arm1=arm(d["robot1"]), arm2=arm(d["robot2"]),
                              T_R1_R2=_arr(d["T_R1_R2"]),
                              torch_tool=_arr(d["torch_tool"]),
                              carrier_tool=_arr(d["carrier_tool"]))


def _positioner(d: dict) -> PositionerKinematics:
    from ..robots import fdv8

    if "robot" in d:  # an arm robot with its torch on the flange
        tool = _arr(d["torch_tool"])
        robot = fdv8.arm_model(_source(d["robot"]).load(), tool, d["robot"].get("label"))
        return PositionerKinematics(cell=fdv8.make_cell(0.0, d["positioner"], robot),
                                    torch_tool=tool)
    cell = fdv8.make_cell(float(d["torch_tilt"]), d["positioner"])
    row = cell.robot.chain.rows[5]
    tool = tf.make(p=np.array([0.0, 0.0, row.d])) @ tf.make(R=tf.rot("x", row.alpha))
    return PositionerKinematics(cell=cell, torch_tool=tool)


#: cell kind -> builder of its kinematics from plan.json's ``kinematics``
_BUILDERS: dict[str, Callable[[dict], Any]] = {
    "zhang2012": _two_robot,
    "my2019_positioner": _positioner,
}


def _source_info(src: Any) -> dict:
    """plan.json's record of a scene robot (robots.source.RobotSource): its registered name,
    or its URDF file (absolute path), links and package root."""
    if src.is_opw:
        return {"name": src.name, "opw": src.opw_table(), "where": src.where}
    if not src.is_file:
        return {"name": src.name}
    out = {"urdf": str(src.urdf)}
    for key in ("base_link", "tool_link", "package_path"):
        if getattr(src, key) is not None:
            out[key] = str(getattr(src, key))
    return out


def _zhang_info(task: Any) -> dict:
    return {"kinematics": {"robot1": _source_info(task.robot1),
                           "robot2": _source_info(task.robot2), "T_R1_R2": task.T_R1_R2.tolist(),
                           "torch_tool": task.T_E1_T1.tolist(),
                           "carrier_tool": (task.T_E2_T2 @ task.T_T2_u).tolist()},
            "weld_speed_m_s": float(task.weld.speed), "ramp_s": float(task.weld.ramp),
            "default_dialects": ["rapid"]}


def _positioner_info(task: Any) -> dict:
    if task.seam is None:
        h = task.helix
        speed = float(np.hypot(h.radius * h.omega, h.feed))
    else:
        speed = float(task.seam.speed)
    kin = {"torch_tilt": float(task.torch_tilt), "positioner": task.positioner}
    if task.robot_source is not None:
        kin.update(robot={**_source_info(task.robot_source), "label": task.robot},
                   torch_tool=task.torch_tool.tolist())
    return {"kinematics": kin,
            "weld_speed_m_s": speed, "ramp_s": float(task.ramp),
            "default_dialects": ["rapid", "krl"]}


_INFO: dict[str, Callable[[Any], dict]] = {
    "zhang2012": _zhang_info,
    "my2019_positioner": _positioner_info,
}


def supported(cell: str) -> bool:
    return cell in _BUILDERS


def run_info(cell: str, task: Any) -> dict:
    """What plan.json records of the cell's kinematics, weld speed (m/s), ramp (s) and default
    dialects."""
    return _INFO[cell](task)


def kinematics(cell: str, d: dict) -> Any:
    """The cell's program kinematics from plan.json's ``kinematics``."""
    if cell not in _BUILDERS:
        raise InputError(f"no robot program for cell kind {cell!r} (programs exist for "
                         f"{', '.join(sorted(_BUILDERS))})")
    return _BUILDERS[cell](d)
