"""The two-robot cell of Zhang & Ouyang (2012): scene tables, model, planner, metrics.

The kind itself is ``cell.KIND`` (``cells.get`` imports it on first use).
"""
