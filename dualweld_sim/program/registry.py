"""The dialect registry: each controller language is one package with a writer and a reader.

``get(name)`` imports ``dualweld_sim/program/<name>/__init__.py`` on first use and returns its
``DIALECT`` (a :class:`Dialect`); ``names()`` lists them. Kept free of heavy imports: the scene
reader validates ``[export] dialects`` against ``names()``.
"""
from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: dialect name -> (package, the controller it targets)
_DIALECTS: dict[str, str] = {
    "rapid": "ABB IRC5, RobotWare 6 RAPID (MultiMove, Arc)",
    "krl": "KUKA KR C4, KSS 8.3 KRL",
}


@dataclass(frozen=True)
class Dialect:
    """One controller language.

    ``render(desc) -> {file name: text}`` writes a program description
    (``program.description``); ``read(folder) -> ReadProgram`` parses the files back (``program.readback``,
    nothing shared with the writer); ``cells`` the cell kinds it can program; ``folder`` the
    sub-folder of ``program/`` it writes into; ``controller`` the controller and version."""

    name: str
    controller: str
    folder: str
    cells: tuple[str, ...]
    render: Callable[[Any], dict[str, str]]
    read: Callable[[Path], Any]
    #: does this folder hold a program of the dialect
    detect: Callable[[Path], bool]


def names() -> list[str]:
    """The registered dialects."""
    return sorted(_DIALECTS)


def get(name: str) -> Dialect:
    """The dialect ``name`` (KeyError for an unknown one)."""
    if name not in _DIALECTS:
        raise KeyError(f"unknown dialect {name!r}; available: {', '.join(names())}")
    return importlib.import_module(f"{__package__}.{name}").DIALECT
