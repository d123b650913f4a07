"""Named robot models: ``robots.get(name)`` and ``robots.names()``."""
from __future__ import annotations

from collections.abc import Callable

from ..errors import InputError
from .arm import Arm, JointLimits
from . import zhang2012

_REGISTRY: dict[str, Callable[[], Arm]] = {
    "zhang2012_arm": zhang2012.make_arm,
}


def names() -> list[str]:
    """Names of every registered robot model."""
    return sorted(_REGISTRY)


def register(name: str, factory: Callable[[], Arm]) -> None:
    """Add a robot model under ``name`` (replaces an existing one)."""
    _REGISTRY[name] = factory


def get(name: str) -> Arm:
    """A fresh robot model by name; InputError lists the valid names."""
    try:
        return _REGISTRY[name]()
    except KeyError:
        raise InputError(f"unknown robot {name!r}; available robots: {', '.join(names())}") from None


__all__ = ["Arm", "JointLimits", "get", "names", "register"]
