"""Kinematics: DH chains, forward kinematics, Jacobians, closed-form IK and branch choice."""
from .dh import DHChain, DHConvention, DHRow

__all__ = ["DHChain", "DHConvention", "DHRow"]
