"""A solved pass of either law, and its measurement (path, axis, downhand, speeds)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .chain import RedundantChain
from .targets import WORLD_UP, TimedSeam, torch_axis_frame


@dataclass(frozen=True)
class ClikResult:
    """A solved pass. Arrays are per sample (N,) unless noted; SI units, radians.

    ``path_error``: |x_d - x| (m) of the torch tip in W; ``axis_error``: angle (rad) between the
    torch axis and its set direction; ``downhand_deviation``: angle (rad) between the seam normal
    in world and +z; ``qdot``: central finite differences of ``q`` at the sampling step
    (one-sided at the ends); ``iterations``: Newton iterations per sample (the paper law takes
    one Euler step per sample: 0); ``residuals`` (N, max_iter + 1): residual norm before each
    iteration and after the last, NaN-padded (empty for the paper law).
    """

    law: str
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    path_error: np.ndarray
    axis_error: np.ndarray
    downhand_deviation: np.ndarray
    iterations: np.ndarray
    residuals: np.ndarray
    in_range: np.ndarray
    speed_ratio: np.ndarray  # (n,) max |qdot_j| / max_speed_j
    dt: float
    run_time: float
    midpoint_path_error: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def max_path_error(self) -> float:
        return float(np.max(self.path_error))

    @property
    def max_axis_error(self) -> float:
        return float(np.max(self.axis_error))

    @property
    def max_downhand_deviation(self) -> float:
        return float(np.max(self.downhand_deviation))

    def summary(self) -> dict:
        """Plain-number summary (SI, plus degrees where named ``_deg``) for reports and --json."""
        out = {
            "law": self.law, "dt_s": self.dt, "samples": int(len(self.t)),
            "max_path_error_m": self.max_path_error,
            "max_axis_error_deg": float(np.rad2deg(self.max_axis_error)),
            "max_downhand_deviation_deg": float(np.rad2deg(self.max_downhand_deviation)),
            "all_in_range": bool(np.all(self.in_range)),
            "speed_ratio": [float(r) for r in self.speed_ratio],
            "max_speed_ratio": float(np.max(self.speed_ratio)),
            "positioner_turn_deg": float(np.rad2deg(self.q[-1, -1] - self.q[0, -1])),
            "run_time_s": self.run_time,
        }
        if self.iterations.size and self.iterations.max() > 0:
            out["max_iterations"] = int(self.iterations.max())
            out["mean_iterations"] = float(self.iterations.mean())
        if self.midpoint_path_error.size:
            out["max_midpoint_path_error_m"] = float(self.midpoint_path_error.max())
        return out


def downhand_deviation(cell: RedundantChain, seam: TimedSeam, t: np.ndarray, q: np.ndarray
                       ) -> np.ndarray:
    """Angle (rad, (N,)) between the seam normal at t (expressed in world B) and world +z."""
    n_w = seam.seam_frame(t)[..., 1]
    n_b = np.einsum("...ij,...j->...i", cell.fk_work(q)[..., :3, :3], n_w)
    return np.arccos(np.clip(n_b @ WORLD_UP, -1.0, 1.0))


def _axis_error(T: np.ndarray, seam: TimedSeam, t: np.ndarray, work_angle: float,
                travel_angle: float) -> np.ndarray:
    """Angle (rad, (N,)) between the torch axis of the poses T (N, 4, 4) in W and its set one."""
    a_set = torch_axis_frame(seam, t, work_angle, travel_angle)[..., 2]
    a = T[:, :3, 2]
    return np.arctan2(np.linalg.norm(np.cross(a, a_set), axis=-1), np.sum(a * a_set, axis=-1))


def _midpoint_path_error(cell: RedundantChain, seam: TimedSeam, t: np.ndarray, q: np.ndarray
                         ) -> np.ndarray:
    """Path error (m, (N - 1,)) halfway between samples, the joints interpolated linearly
    between them as a controller would."""
    qm = 0.5 * (q[1:] + q[:-1])
    tm = 0.5 * (t[1:] + t[:-1])
    return np.linalg.norm(seam.position(tm) - cell.fk_tool_in_work(qm)[:, :3, 3], axis=-1)


def measure_pass(law: str, cell: RedundantChain, seam: TimedSeam, t: np.ndarray, q: np.ndarray,
                 iterations: np.ndarray, residuals: np.ndarray, dt: float, run_time: float,
                 work_angle: float, travel_angle: float, midpoint: bool) -> ClikResult:
    """Measure a pass solved at seam times t (N,) s, joints q (N, n) rad (vectorised)."""
    T = cell.fk_tool_in_work(q)
    qdot = np.gradient(q, dt, axis=0, edge_order=1)
    mid = np.zeros(0)
    if midpoint and len(t) > 1:
        mid = _midpoint_path_error(cell, seam, t, q)
    return ClikResult(law=law, t=t, q=q, qdot=qdot,
                      path_error=np.linalg.norm(seam.position(t) - T[:, :3, 3], axis=-1),
                      axis_error=_axis_error(T, seam, t, work_angle, travel_angle),
                      downhand_deviation=downhand_deviation(cell, seam, t, q),
                      iterations=iterations, residuals=residuals, in_range=cell.in_range(q),
                      speed_ratio=np.max(np.abs(qdot), axis=0) / cell.max_speed, dt=dt,
                      run_time=run_time, midpoint_path_error=mid)
