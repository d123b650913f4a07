"""Seams: curves on the workpiece with a moving frame (point, tangent, surface normal).

Every seam is expressed in the workpiece frame ``work_frame`` (the papers' frame u), metres.
"""
from .base import Seam, SeamFrames, ParametricSeam, resample_arclength
from .mitre import MitreOvalSeam

__all__ = ["Seam", "SeamFrames", "ParametricSeam", "MitreOvalSeam", "resample_arclength"]
