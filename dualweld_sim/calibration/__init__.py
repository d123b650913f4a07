"""Relative base-frame calibration of two robots from touch points (Zhang & Ouyang 2012, Sect. 2.2).

``calibrate(p_R1, p_R2, q_r2)`` returns a :class:`Calibration` with ``T_R1_R2`` (frame R2 in R1,
metres) and per-point residuals; see ``docs/calibration.md``.
"""
from .methods import (
    Calibration,
    ToolFit,
    calibrate,
    calibrate_joints,
    fit_tool,
    is_joint1_rotation,
    least_squares,
    residuals,
    three_point,
    tool_tip_positions,
)
from .touch_points import TouchPoints, TouchPositions, load_positions, load_touch_points

__all__ = [
    "Calibration",
    "ToolFit",
    "TouchPoints",
    "TouchPositions",
    "calibrate",
    "calibrate_joints",
    "fit_tool",
    "is_joint1_rotation",
    "least_squares",
    "load_positions",
    "load_touch_points",
    "residuals",
    "three_point",
    "tool_tip_positions",
]
