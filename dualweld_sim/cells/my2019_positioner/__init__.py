"""The robot + positioner cell of My et al. (2019): scene tables, model, planner, metrics.

The kind itself is ``cell.KIND`` (``cells.get`` imports it on first use).
"""
