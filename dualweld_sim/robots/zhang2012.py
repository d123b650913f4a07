"""The 6-DOF arm of Zhang & Ouyang (2012), Table 1 (modified DH, Craig).

Table 1's first column came through garbled in our copy; its rows are joints 1..6 in order.
Lengths: a1 = 250, a2 = 875, a3 = 31, d3 = 0, d4 = 1100 mm. With zero joint offsets the recorded
joint angles of Tables 2 and 3 put the calibration tool tips on a common 303 mm (Robot1) and
210 mm (Robot2) offset along the flange z axis to within 0.011 mm, which confirms this reading.
"""
from __future__ import annotations

import numpy as np

from ..kinematics.dh import DHChain, DHConvention, DHRow
from .arm import Arm, JointLimits

#: (alpha_{i-1} deg, a_{i-1} mm, d_i mm) of Table 1
TABLE1_MDH = (
    (0.0, 0.0, 0.0),
    (-90.0, 250.0, 0.0),
    (0.0, 875.0, 0.0),
    (-90.0, 31.0, 1100.0),
    (90.0, 0.0, 0.0),
    (-90.0, 0.0, 0.0),
)
#: working ranges (deg) and maximum speeds (deg/s) of Table 1
TABLE1_RANGES_DEG = [(-180.0, 180.0), (-120.0, 70.0), (-70.0, 220.0), (-350.0, 350.0),
                     (-130.0, 130.0), (-355.0, 355.0)]
TABLE1_SPEEDS_DEG_S = [90.0, 90.0, 90.0, 110.0, 110.0, 200.0]


def make_arm() -> Arm:
    """The Table-1 arm, in metres and radians."""
    rows = tuple(DHRow(alpha=np.deg2rad(al), a=a * 1e-3, d=d * 1e-3) for al, a, d in TABLE1_MDH)
    return Arm(
        name="zhang2012_arm",
        chain=DHChain(rows=rows, convention=DHConvention.MODIFIED),
        limits=JointLimits.from_deg(TABLE1_RANGES_DEG, TABLE1_SPEEDS_DEG_S),
        description="6R arm of Zhang & Ouyang 2012, Table 1 (modified DH)",
    )
