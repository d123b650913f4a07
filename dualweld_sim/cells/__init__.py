"""Cell kinds: ``cells.get(kind)`` and ``cells.names()``, like ``robots.get``.

Each kind is one folder here (``zhang2012/``: two 6-DOF arms, one holds the torch and one the
part; ``my2019_positioner/``: a welding robot and a rotary positioner as one redundant chain)
that implements :class:`~dualweld_sim.cells.base.CellKind`. A kind is imported when it is first
asked for, so loading a scene of one cell never imports another.
"""
from __future__ import annotations

import importlib

from ..errors import InputError
from .base import Analysis, CellKind, CellModel, JointSet, PlotTarget

#: kind name -> module that defines ``KIND`` (a CellKind)
_MODULES: dict[str, str] = {
    "zhang2012": "dualweld_sim.cells.zhang2012.cell",
    "my2019_positioner": "dualweld_sim.cells.my2019_positioner.cell",
}
_LOADED: dict[str, CellKind] = {}


def names() -> list[str]:
    """Names of every registered cell kind."""
    return sorted(set(_MODULES) | set(_LOADED))


def register(kind: CellKind) -> None:
    """Add a cell kind under ``kind.name`` (replaces an existing one)."""
    _LOADED[kind.name] = kind


def get(name: str) -> CellKind:
    """The cell kind by name; InputError lists the valid names."""
    if name not in _LOADED:
        if name not in _MODULES:
            raise InputError(f"unknown cell {name!r}; available cells: {', '.join(names())}")
        _LOADED[name] = importlib.import_module(_MODULES[name]).KIND
    return _LOADED[name]


__all__ = ["Analysis", "CellKind", "CellModel", "JointSet", "PlotTarget", "get", "names",
           "register"]
