"""Downhand task: where the part must be so the current seam point sits at the welding spot.

Non-master/slave planning (Zhang & Ouyang, Sect. 3): the operator gives the pose-vs-time
function T_u(t) of the work frame u in R1. We choose it so that the seam point being welded
stays at a fixed welding spot W with its surface normal pointing up (against gravity, Sect. 4)
and its tangent along a fixed horizontal travel direction:

    T_u(t) = W @ inv(S_u(t)),   S_u = seam frame (x tangent, z normal) in u.

The torch tip frame T1 in the seam frame holds the torch axis (T1's z, the wire direction into
the work) at the work and travel angles; it is fixed in R1 because W is.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import transforms as tf
from ..seams.base import SeamFrames


@dataclass(frozen=True)
class TorchAngles:
    """Torch attitude relative to the seam frame, radians.

    travel: push (+) / drag (-) angle, tilting the wire toward the travel direction;
    work: tilt about the seam tangent (toward the seam frame's +y); roll: about the torch axis.
    """

    travel: float = 0.0
    work: float = 0.0
    roll: float = 0.0

    def T_S_T1(self) -> np.ndarray:
        """Torch tip frame in the seam frame (4, 4): z = wire direction (into the part)."""
        R = tf.rot("x", self.work) @ tf.rot("y", -self.travel) @ tf.rot("x", np.pi) \
            @ tf.rot("z", self.roll)
        return tf.make(R)


@dataclass(frozen=True)
class WeldSpot:
    """The fixed welding spot W in R1: position (m) and the yaw (rad) of the travel direction."""

    position: np.ndarray
    travel_yaw: float

    def pose(self) -> np.ndarray:
        """W (4, 4) in R1: x = travel direction (horizontal), z = up."""
        return tf.make(tf.rot("z", self.travel_yaw), self.position)


def work_frame_poses(spot: WeldSpot, frames: SeamFrames) -> np.ndarray:
    """T_u(t) (N, 4, 4) in R1 that bring each seam sample to the spot, normal up."""
    return spot.pose() @ tf.inv(frames.poses())


def torch_pose(spot: WeldSpot, angles: TorchAngles) -> np.ndarray:
    """T_R1_T1: the torch tip frame in R1 while welding (4, 4)."""
    return spot.pose() @ angles.T_S_T1()


def torch_frames(work: np.ndarray, travel: np.ndarray, roll: float) -> np.ndarray:
    """``TorchAngles(travel, work, roll).T_S_T1()`` for arrays of work and travel angles (N,)
    rad: the torch tip frames in the seam frame (N, 4, 4)."""
    work, travel = np.asarray(work, float), np.asarray(travel, float)
    cw, sw, ct, st = np.cos(work), np.sin(work), np.cos(-travel), np.sin(-travel)
    one, zero = np.ones_like(work), np.zeros_like(work)
    Rx = np.stack([np.stack([one, zero, zero], -1), np.stack([zero, cw, -sw], -1),
                   np.stack([zero, sw, cw], -1)], -2)
    Ry = np.stack([np.stack([ct, zero, st], -1), np.stack([zero, one, zero], -1),
                   np.stack([-st, zero, ct], -1)], -2)
    fixed = tf.rot("x", np.pi) @ tf.rot("z", roll)
    T = np.zeros(work.shape + (4, 4))
    T[..., :3, :3] = Rx @ Ry @ fixed
    T[..., 3, 3] = 1.0
    return T
