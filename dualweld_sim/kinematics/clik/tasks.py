"""The lower-priority objectives of our law: downhand (secondary) and joint limits (last)."""
from __future__ import annotations

import numpy as np

from .chain import RedundantChain
from .targets import WORLD_UP


def cross3(a, b) -> list[float]:
    """a x b of two 3-vectors as Python floats (np.cross's formula, without its overhead)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return [a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0]


def limits_gradient(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Gradient of H = 1/(2n) sum(((q - mid) / half_range)^2), (n,) per rad."""
    mid = 0.5 * (lower + upper)
    half = 0.5 * (upper - lower)
    return (q - mid) / (len(q) * half ** 2)


def downhand_task(cell: RedundantChain, q: np.ndarray, n_w: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Downhand error and its Jacobian (rows, n) for the seam normal n_w (3,) given in W.

    One-axis positioner: the signed angle (rad) about its axis from the normal in world to +z,
    moved with unit gain by the positioner joint. Two axes: the normal's horizontal components
    in world (to be zeroed, with the normal up), moved by ``a_i x n`` per positioner joint i.
    """
    n = cell.n
    n_b = cell.fk_work(q)[:3, :3] @ n_w
    if n - cell.n_robot == 1:
        ax, _ = cell.positioner_axis
        e2 = np.arctan2(ax @ np.array(cross3(n_b.tolist(), WORLD_UP.tolist())),
                        n_b @ WORLD_UP)
        J2 = np.zeros((1, n))
        J2[0, -1] = 1.0
        return np.array([e2]), J2
    axes, _ = cell.positioner_axes(q)
    J2 = np.zeros((2, n))
    J2[:, cell.n_robot:] = np.cross(axes, n_b)[:, :2].T
    return -n_b[:2], J2
