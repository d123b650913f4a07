"""A 6-axis arm: its DH chain, joint ranges and speed limits, with FK, Jacobian and exact IK.

The IK is the closed-form solver of :mod:`dualweld_sim.kinematics.closed_form` that accepts the
chain's layout (spherical wrist or UR-type offset wrist); ``Arm.ik_solver`` names it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..kinematics import branches, closed_form
from ..kinematics.dh import DHChain


@dataclass(frozen=True)
class JointLimits:
    """Per-joint range (rad) and maximum speed (rad/s), arrays of shape (n,)."""

    lower: np.ndarray
    upper: np.ndarray
    max_speed: np.ndarray

    @classmethod
    def from_deg(cls, ranges_deg: list[tuple[float, float]], speeds_deg_s: list[float]
                 ) -> "JointLimits":
        r = np.deg2rad(np.asarray(ranges_deg, dtype=float))
        return cls(lower=r[:, 0], upper=r[:, 1], max_speed=np.deg2rad(speeds_deg_s))


@dataclass(frozen=True)
class Arm:
    """A serial arm model; poses are flange frames in the arm's base frame (metres, radians)."""

    name: str
    chain: DHChain
    limits: JointLimits
    description: str = ""
    #: weights of the joint-motion distance used to rank IK solutions (default 1 / max speed:
    #: the distance then approximates the time each joint needs)
    ik_weights: np.ndarray | None = field(default=None)

    def __post_init__(self) -> None:
        # ValueError (naming what does not fit each solver) unless a closed form applies
        object.__setattr__(self, "_solver", closed_form.select(self.chain))

    @property
    def ik_solver(self) -> closed_form.ClosedFormSolver:
        """The closed-form solver this arm's IK uses."""
        return self._solver

    @property
    def ik_description(self) -> str:
        """Which IK this arm gets, in words (``scene check``)."""
        return self._solver.description

    def _solve(self, T: np.ndarray, free_ref: np.ndarray | float
               ) -> tuple[np.ndarray, np.ndarray]:
        """All branches of poses T (..., 4, 4): q (..., 8, 6), reachable (..., 8)."""
        return self._solver.solve(self.chain, T, free_ref)

    @property
    def n(self) -> int:
        return self.chain.n

    @property
    def weights(self) -> np.ndarray:
        return self.ik_weights if self.ik_weights is not None else 1.0 / self.limits.max_speed

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Flange pose(s): q (..., 6) rad -> (..., 4, 4) in the base frame, metres."""
        return self.chain.fk(q)

    def jacobian(self, q: np.ndarray, tool: np.ndarray | None = None) -> np.ndarray:
        """Geometric Jacobian (..., 6, 6) of a flange-fixed point (``tool`` in flange frame, m)."""
        return self.chain.jacobian(q, tool)

    def in_range(self, q: np.ndarray) -> np.ndarray:
        """True where q (..., 6) lies within the joint ranges."""
        return branches.in_range(q, self.limits.lower, self.limits.upper)

    def ik_branches(self, T: np.ndarray, theta4_ref: np.ndarray | float = 0.0
                    ) -> tuple[np.ndarray, np.ndarray]:
        """The 8 closed-form branches of poses T (..., 4, 4): q (..., 8, 6) in (-pi, pi], reachable mask.

        ``theta4_ref``: the value of the joint free at a wrist singularity (joint 4 for a
        spherical wrist, joint 6 for an offset wrist: ``ik_solver.free_joint``)."""
        return self._solve(T, theta4_ref)

    def ik(self, T: np.ndarray, q_ref: np.ndarray | None = None) -> np.ndarray:
        """Every in-range joint vector reaching the single pose T (4, 4): (k, 6), k may be 0.

        Includes the +-2pi twins of joints whose range exceeds 360 deg. Sorted by weighted
        distance to ``q_ref`` when given (nearest first). At a wrist singularity the free joint
        (``ik_solver.free_joint``) is taken from ``q_ref`` (0 without it).
        """
        T = np.asarray(T, dtype=float)
        if T.shape != (4, 4):
            raise ValueError(f"ik takes one 4x4 pose, got shape {T.shape}")
        t4 = 0.0 if q_ref is None else float(q_ref[self._solver.free_joint])
        q, reach = self._solve(T, t4)
        lo, hi = self.limits.lower, self.limits.upper
        sols = branches.expand_twins(q[reach], lo, hi)
        sols = branches.unique_rows(sols)
        if q_ref is not None and len(sols):
            d = np.sum(self.weights * np.abs(sols - np.asarray(q_ref, dtype=float)), axis=-1)
            sols = sols[np.argsort(d, kind="stable")]
        return sols

    def track(self, T: np.ndarray, q_start: np.ndarray) -> branches.TrackResult:
        """Continuous joint path through poses T (N, 4, 4), starting nearest to q_start.

        q_start (6,) gives one track, (C, 6) C tracks at once (see branches.track).
        """
        T = np.asarray(T, dtype=float)
        q_start = np.asarray(q_start, dtype=float)
        # the free joint at a wrist singularity: hold the start value (tracking then keeps it
        # continuous)
        q, reach = self._solve(T, np.atleast_2d(q_start)[0, self._solver.free_joint])
        return branches.track(q, reach, q_start, self.weights, self.limits.lower,
                              self.limits.upper)
