"""What the two-robot planner returns: the common Plan with the planner's own record."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ....planning.downhand import TorchAngles, WeldSpot
from ....planning.plan import Plan


@dataclass(frozen=True)
class ZhangPlanDetail:
    """What the two-robot planner records beside the common :class:`Plan`: the torch tip pose
    in R1 while welding (4, 4), the torch angles and the welding spot it planned for, and the
    weld arcs planned (``context.WeldArc``, in the order welded)."""

    T_R1_T1: np.ndarray
    torch_angles: TorchAngles
    spot: WeldSpot
    arcs: tuple = ()


def zhang_plan(T_R1_T1: np.ndarray, torch_angles: TorchAngles, spot: WeldSpot, arcs: tuple = (),
               **fields) -> Plan:
    """A :class:`Plan` of the two-robot cell (``fields``: the Plan's own; q (N, 12) rad, r1
    joints 1-6 then r2 joints 1-6; seam arrays in work_frame)."""
    return Plan(T_S_T1=torch_angles.T_S_T1(),
                detail=ZhangPlanDetail(T_R1_T1, torch_angles, spot, tuple(arcs)), **fields)
