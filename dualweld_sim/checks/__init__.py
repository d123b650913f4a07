"""Checks of a simulated pass: collisions and clearance, limits, speeds, seam, downhand, torch."""
from .check import Check
from .evaluate import evaluate

__all__ = ["Check", "evaluate"]
