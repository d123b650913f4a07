"""The robot + positioner cell of My et al. (2019): scene tables, model, planner, metrics."""
from .cell import KIND

__all__ = ["KIND"]
