"""Named robot models: ``robots.get(name)`` and ``robots.names(cell=...)``.

Each robot is registered with the cell kinds that can use it: the two-robot cell takes arms
(:class:`~dualweld_sim.robots.arm.Arm`, a spherical wrist or an offset one), the robot +
positioner cell the FD-V8 welding robot (:class:`~dualweld_sim.robots.fdv8.SerialModel`).
"""
from __future__ import annotations

from collections.abc import Callable

from .. import resources
from ..errors import InputError
from .arm import Arm, JointLimits
from . import zhang2012

_REGISTRY: dict[str, Callable[[], Arm]] = {
    "zhang2012_arm": zhang2012.make_arm,
}
#: the cell kinds each robot can be used in
_CELLS: dict[str, tuple[str, ...]] = {"zhang2012_arm": ("zhang2012",)}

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
_CELLS.update({"zhang2012_arm_urdf": ("zhang2012",), "ur5e": ("zhang2012",)})


def _opw_robot(key: str, name: str) -> Callable[[], Arm]:
    def make():
        from .opw import bundled
        return bundled(key, name)()
    return make


# robots given by OPW parameters (robots.opw: opw_kinematics' tested example sets, limits from
# the ros-industrial URDFs)
_REGISTRY["abb_irb2400_opw"] = _opw_robot("abb_irb2400_10", "abb_irb2400_opw")
_REGISTRY["kuka_kr6_r700_sixx_opw"] = _opw_robot("kuka_kr6_r700_sixx", "kuka_kr6_r700_sixx_opw")
_CELLS.update({"abb_irb2400_opw": ("zhang2012",), "kuka_kr6_r700_sixx_opw": ("zhang2012",)})
# every 6-axis arm can also be the welding robot of the robot + positioner cell (with a torch on
# its flange: robots.fdv8.arm_model)
_CELLS.update({n: cells + ("my2019_positioner",) for n, cells in _CELLS.items()
               if "zhang2012" in cells})


def _opw_mjcf(name: str) -> Callable[[], object]:
    """Factory of a registered OPW robot's single-arm MuJoCo spec, generated from its
    parameters (``OpwArm.urdf_text``: cylinder links, envelope inertia)."""
    def make():
        from .source import opw_urdf_file
        from .urdf_mjcf import urdf_to_mjcf
        return urdf_to_mjcf(opw_urdf_file(get(name), name), name=name)
    return make


def _fdv8():
    from .fdv8 import make_fdv8
    return make_fdv8()


# the FD-V8 of My et al. (Table I), with the paper's torch tilt; the positioner cell builds it
# with the scene's torch_tilt_deg (robots.fdv8.make_cell)
_REGISTRY["fdv8"] = _fdv8
_CELLS["fdv8"] = ("my2019_positioner",)


def _bundled_mjcf(relpath: str) -> Callable[[], object]:
    """Factory of the single-arm MuJoCo spec of a bundled model: an MJCF file, or a URDF
    converted with robots.urdf_mjcf.urdf_to_mjcf."""
    def make():
        import mujoco

        path = resources.model_file(relpath)
        if relpath.endswith(".urdf"):
            from .urdf_mjcf import urdf_to_mjcf
            return urdf_to_mjcf(path, name=path.stem)
        return mujoco.MjSpec.from_file(str(path))
    return make


#: the bundled file (under models/) each robot's own single-arm MuJoCo model comes from
_MJCF_FILES: dict[str, str] = {
    "zhang2012_arm": "zhang2012_arm/zhang2012_arm.xml",
    "zhang2012_arm_urdf": "zhang2012_arm/zhang2012_arm.urdf",
    "ur5e": "ur5e/ur5e.urdf",
    "fdv8": "fdv8/fdv8.xml",
}
#: each robot's own single-arm MuJoCo model (what a cell simulates for it)
_MJCF: dict[str, Callable] = {name: _bundled_mjcf(rel) for name, rel in _MJCF_FILES.items()}
_MJCF.update({n: _opw_mjcf(n) for n in ("abb_irb2400_opw", "kuka_kr6_r700_sixx_opw")})


def model_file_of(name: str) -> str | None:
    """The bundled file (path under models/) robot ``name``'s MuJoCo model is made from."""
    return _MJCF_FILES.get(name) if name in _MJCF else None


def names(cell: str | None = None) -> list[str]:
    """Names of every registered robot model (those usable in cell kind ``cell``)."""
    return sorted(n for n in _REGISTRY if cell is None or cell in _CELLS.get(n, ()))


def register(name: str, factory: Callable[[], Arm], cells: tuple[str, ...] = ("zhang2012",),
             mjcf: Callable | None = None) -> None:
    """Add a robot model under ``name`` for the cell kinds ``cells`` (replaces an existing
    one); ``mjcf`` makes its single-arm MuJoCo spec (a cell cannot simulate it without)."""
    _REGISTRY[name] = factory
    _CELLS[name] = tuple(cells)
    _MJCF_FILES.pop(name, None)
    if mjcf is not None:
        _MJCF[name] = mjcf
    else:
        _MJCF.pop(name, None)


def mjcf(name: str):
    """A fresh single-arm ``mujoco.MjSpec`` of the registered robot ``name`` (joints
    ``joint1``.., site ``flange``); InputError if it has none."""
    if name not in _MJCF:
        raise InputError(f"robot {name!r} has no MuJoCo model: register it with mjcf=..., or "
                         "name its URDF file in the scene")
    return _MJCF[name]()


def get(name: str, cell: str | None = None) -> Arm:
    """A fresh robot model by name (one usable in cell kind ``cell``); InputError lists the
    valid names."""
    if name not in names(cell):
        raise InputError(f"unknown robot {name!r}; available robots: {', '.join(names(cell))}")
    return _REGISTRY[name]()


def ik_summary(robot) -> str:
    """Which IK ``robot`` gets and why, in words (``scene check``): the closed-form solver of an
    Arm, or damped least squares with the reason no closed form applies."""
    desc = getattr(robot, "ik_description", None)
    if desc:
        return desc
    return f"{getattr(robot, 'ik_method', 'unknown')} IK ({type(robot).__name__})"


__all__ = ["Arm", "JointLimits", "get", "ik_summary", "mjcf", "model_file_of", "names", "register"]
