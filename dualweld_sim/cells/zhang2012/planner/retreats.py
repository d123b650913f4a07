"""Where r1 may wait while r2 makes a joint-space move that does not clear with r1 lifted.

Joint values in rad; poses in R1 (world), metres.
"""
from __future__ import annotations

import numpy as np

from .... import transforms as tf
from ....robots.arm import Arm
from .context import PassContext

#: while r2 makes a move that does not clear with r1 lifted, r1 may wait at its home, else its
#: lifted pose turned this much (deg) about its base axis (joint 1, within its range), else
#: the torch lifted this much (m) further along its axis or straight up (tried in this order)
RETREAT_TURNS_DEG = (30.0, -30.0, 60.0, -60.0, 90.0, -90.0)
RETREAT_EXTRA = (0.15, 0.3)


def _turned_poses(arm: Arm, lifted: np.ndarray) -> list[np.ndarray]:
    """r1's lifted joints (6,) rad turned by each of RETREAT_TURNS_DEG about its base axis
    (joint 1), those within joint 1's range."""
    lo, hi = arm.limits.lower[0], arm.limits.upper[0]
    poses = []
    for turn in RETREAT_TURNS_DEG:
        R = np.array(lifted, float)
        R[0] += np.deg2rad(turn)
        if lo <= R[0] <= hi:
            poses.append(R)
    return poses


def _higher_poses(ctx: PassContext, arm: Arm, lifted: np.ndarray) -> list[np.ndarray]:
    """r1's joints (6,) rad with the torch lifted RETREAT_EXTRA (m) further, along its axis and
    straight up (world z), in that order per extra: the IK solution nearest ``lifted``."""
    poses = []
    for extra in RETREAT_EXTRA:
        T_axis = ctx.T_R1_T1 @ tf.make(p=np.array([0.0, 0.0, -(ctx.lift + extra)]))
        T_up = tf.make(p=np.array([0.0, 0.0, extra])) @ ctx.T_R1_T1 @ \
            tf.make(p=np.array([0.0, 0.0, -ctx.lift]))
        for T in (T_axis, T_up):
            sols = arm.ik(T @ tf.inv(ctx.T_E1_T1), q_ref=lifted)
            if len(sols):
                poses.append(sols[0])
    return poses


def r1_retreat_poses(ctx: PassContext, arm: Arm, home1: np.ndarray, lifted: np.ndarray
                     ) -> list[np.ndarray]:
    """Where r1 (joints (6,) rad) may wait while r2 moves, in the order tried: its home, then
    the lifted pose turned about r1's base axis, then the torch lifted further along its axis
    and straight up from the lifted pose; no two alike."""
    poses = [np.asarray(home1, float)] + _turned_poses(arm, lifted)
    for P in _higher_poses(ctx, arm, lifted):
        if not any(np.allclose(P, Q) for Q in poses):
            poses.append(P)
    return poses
