"""The two-robot cell of Zhang & Ouyang (2012): scene tables, model, planner, metrics."""
from .cell import KIND

__all__ = ["KIND"]
