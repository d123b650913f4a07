"""Model joints <-> controller joints: the one place that maps them (for the program export).

The model's joint values q are those of the robot description (URDF / DH / OPW: each joint's
angle relative to the previous link). Most controllers report the same numbers; Fanuc does not
for joint 3: its J3 is the forearm's angle relative to the horizontal (the parallel-link
heritage of its arms), so moving J2 alone leaves the forearm's orientation in space unchanged.
With the model's J2 and J3 axes parallel:

    J3_ctrl = J3 + k J2,    J3 = J3_ctrl - k J2,    k = s2 s3

where s2, s3 = +-1 are the two joints' DH signs (:attr:`DHChain.signs`: -1 where the axis turns
against the chain's common z of the parallel axes). k = +1 when the model's J3 axis points along
J2's (J3_ctrl = J3 + J2), k = -1 when it points against it, as in every ros-industrial Fanuc
URDF (there the same relation is the driver's ``J23_factor = 1``:
``J3_ctrl = J3_ros - J2_ros``, fanuc_driver/fanuc_utils.h ``linkage_transform``). Every other
joint, and every other controller, maps one to one. All arrays (..., 6), radians.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class JointMapping:
    """A linear map between model joints and controller joints: q_ctrl = M q, q = M^-1 q_ctrl."""

    controller: str
    matrix: np.ndarray
    description: str

    def to_controller(self, q: np.ndarray) -> np.ndarray:
        """Controller joint values of model joints q (..., n) rad."""
        return np.asarray(q, dtype=float) @ self.matrix.T

    def from_controller(self, q_ctrl: np.ndarray) -> np.ndarray:
        """Model joint values of controller joints q_ctrl (..., n) rad."""
        return np.asarray(q_ctrl, dtype=float) @ np.linalg.inv(self.matrix).T


def _identity(robot) -> JointMapping:
    return JointMapping("identity", np.eye(robot_n(robot)), "controller joints = model joints")


def fanuc_factor(robot) -> float:
    """k of J3_ctrl = J3 + k J2 for ``robot``: s2 s3 from its DH chain (+1 without one)."""
    chain = getattr(robot, "chain", None)
    signs = getattr(chain, "signs", None)
    if signs is None:  # a URDF robot without a DH description: read the axes at q = 0
        urdf = getattr(robot, "urdf", None)
        if urdf is None:
            return 1.0
        from .urdf import joint_signs  # the same rule the DH extraction applies
        z, _ = urdf.chain.joint_axes(np.zeros(urdf.chain.n))
        signs = joint_signs(z)
    return float(signs[1] * signs[2])


def _fanuc(robot) -> JointMapping:
    k = fanuc_factor(robot)
    M = np.eye(robot_n(robot))
    M[2, 1] = k
    return JointMapping("fanuc", M, f"J3_ctrl = J3 {'+' if k > 0 else '-'} J2 (J2/J3 coupling)")


def robot_n(robot) -> int:
    return int(getattr(robot, "n", 6))


_MAPPINGS: dict[str, Callable[[object], JointMapping]] = {
    "identity": _identity,
    "fanuc": _fanuc,
}


def register(controller: str, factory: Callable[[object], JointMapping]) -> None:
    """Add (or replace) the mapping of a controller kind."""
    _MAPPINGS[controller] = factory


def controllers() -> list[str]:
    """Names of the controller kinds with a mapping."""
    return sorted(_MAPPINGS)


def mapping(robot, controller: str = "identity") -> JointMapping:
    """The joint mapping of ``robot`` on a ``controller`` kind (KeyError lists the kinds)."""
    if controller not in _MAPPINGS:
        raise KeyError(f"no joint mapping for controller {controller!r}; "
                       f"known: {', '.join(controllers())}")
    return _MAPPINGS[controller](robot)


__all__ = ["JointMapping", "controllers", "fanuc_factor", "mapping", "register"]
