"""What the two-robot planner returns: the pass plan, its named segments, a failure."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..downhand import TorchAngles, WeldSpot
from ..plan import PlanFailure, Segment


@dataclass(frozen=True)
class PassPlan:
    """Planned joint trajectory of both robots and the seam being welded at each sample.

    t (N,) s; q (N, 12) rad, r1 joints 1-6 then r2 joints 1-6; weld_index (N,) index into the
    seam arrays (-1 when not welding); seam_* (M, 3) in work_frame; T_u (N, 4, 4) work frame in
    R1 as planned; T_R1_T1 the torch tip pose while welding.
    """

    t: np.ndarray
    q: np.ndarray
    segments: list[Segment]
    weld_index: np.ndarray
    seam_p: np.ndarray
    seam_t: np.ndarray
    seam_n: np.ndarray
    seam_time: np.ndarray
    T_R1_T1: np.ndarray
    torch_angles: TorchAngles
    spot: WeldSpot
    failure: PlanFailure | None = None
    notes: list[str] = field(default_factory=list)
