"""What the closed-loop IK needs of a redundant robot + positioner chain.

``q = [robot joints..., positioner joints...]`` (rad). The task frame is the positioner table
frame W (the torch relative to the turning workpiece); B is the world (robot base) frame.
``robots.fdv8.RedundantCell`` satisfies these protocols structurally; the solver never names it.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


class ChainPose(Protocol):
    """One configuration's kinematics on Python floats.

    ``R_W`` the torch's x, y, z axes in W (3-tuples), ``p_W`` its tip in W (m); ``W_B`` the table
    frame in B as columns (x, y, z, origin); ``jac``: per joint, the Jacobian column
    (vx, vy, vz, wx, wy, wz) of the torch relative to the table, in W, or None when not asked
    for; ``pos_axes_B``: the positioner joint axes in B (3-tuples), with the Jacobian only.
    """

    @property
    def R_W(self) -> tuple: ...

    @property
    def p_W(self) -> tuple: ...

    @property
    def W_B(self) -> tuple: ...

    @property
    def jac(self) -> list | None: ...

    @property
    def pos_axes_B(self) -> list | None: ...


class ToolJacobian(Protocol):
    """The torch pose T_W_tool (4, 4) and its relative geometric Jacobian J (6, n) in W."""

    @property
    def T(self) -> np.ndarray: ...

    @property
    def J(self) -> np.ndarray: ...


@runtime_checkable
class RedundantChain(Protocol):
    """A robot (``n_robot`` joints) plus a one- or two-axis positioner as one chain of ``n``."""

    @property
    def n(self) -> int:
        """Number of joints of the whole chain."""

    @property
    def n_robot(self) -> int:
        """Number of robot joints (the first ones of q); the rest are the positioner's."""

    @property
    def lower(self) -> np.ndarray:
        """Lower joint limits (n,), rad."""

    @property
    def upper(self) -> np.ndarray:
        """Upper joint limits (n,), rad."""

    @property
    def max_speed(self) -> np.ndarray:
        """Maximum joint speeds (n,), rad/s."""

    @property
    def positioner_axis(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit direction (3,) of the (first) positioner axis in B and a point (3,) on it, m."""

    def positioner_axes(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Directions (..., n_p, 3) of the positioner joint axes in B and a point on each."""

    def pose_one(self, q, jacobian: bool = True) -> ChainPose:
        """The torch in W for one configuration q (n,), on Python floats."""

    def tool_in_work(self, q: np.ndarray) -> ToolJacobian:
        """T_W_tool (..., 4, 4) and the relative Jacobian (..., 6, n) in W."""

    def fk_work(self, q: np.ndarray) -> np.ndarray:
        """T_B_W: the table frame in B, q (..., n) -> (..., 4, 4)."""

    def fk_tool_in_work(self, q: np.ndarray) -> np.ndarray:
        """T_W_tool: the torch frame in W, q (..., n) -> (..., 4, 4), m."""

    def in_range(self, q: np.ndarray) -> np.ndarray:
        """True where every joint of q (..., n) lies within its range."""
