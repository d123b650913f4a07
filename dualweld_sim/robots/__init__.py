"""Named robot models: ``robots.get(name)`` and ``robots.names()``."""
from __future__ import annotations

from collections.abc import Callable

from .. import resources
from ..errors import InputError
from .arm import Arm, JointLimits
from . import zhang2012

_REGISTRY: dict[str, Callable[[], Arm]] = {
    "zhang2012_arm": zhang2012.make_arm,
}

def _urdf_robot(name: str, folder: str, file: str) -> Callable[[], Arm]:
    """Factory of a bundled URDF robot, models/<folder>/<file>.urdf (robots.urdf.load_robot;
    yourdfpy is imported on first use)."""
    def make():
        from .urdf import load_robot
        return load_robot(resources.model_file(f"{folder}/{file}.urdf"), name=name)
    return make


# URDF robots written by scripts/gen_urdf.py: the Table-1 arm (recognised as ortho-parallel with
# a spherical wrist: closed-form IK, an Arm) and the Universal Robots UR5e (offset wrist: damped
# least-squares IK, a robots.urdf.UrdfRobot)
_REGISTRY["zhang2012_arm_urdf"] = _urdf_robot("zhang2012_arm_urdf", "zhang2012_arm",
                                              "zhang2012_arm")
_REGISTRY["ur5e"] = _urdf_robot("ur5e", "ur5e", "ur5e")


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
