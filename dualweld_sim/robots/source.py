"""Where a scene's robot comes from: a registered name (``robots.get``) or a URDF file.

A :class:`RobotSource` gives the robot's kinematic model (``load``: what the planner plans
with) and its single-arm MuJoCo spec (``mjcf``: what the cell simulates), from the same source,
so the two are the same robot (the run checks it: ``sim/flange_check``). The MJCF of a URDF
robot is converted with :func:`~dualweld_sim.robots.urdf_mjcf.urdf_to_mjcf`; its kinematics
come from :func:`~dualweld_sim.robots.urdf.load_robot` on the prepared working copy
(:func:`~dualweld_sim.robots.description.prepare_urdf`: checked, off-chain joints held fixed).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import mujoco

from ..errors import InputError
from .description import PreparedUrdf, prepare_urdf


@dataclass(frozen=True)
class RobotSource:
    """A robot by registered ``name``, or by ``urdf`` file (absolute path) with optional base
    and tool links and the root of the package ``package://`` paths name."""

    name: str | None = None
    urdf: Path | None = None
    base_link: str | None = None
    tool_link: str | None = None
    package_path: Path | None = None

    def __post_init__(self) -> None:
        if (self.name is None) == (self.urdf is None):
            raise ValueError("a robot source is a registered name or a URDF file")

    @property
    def label(self) -> str:
        """The registered name, or the URDF file's name."""
        return self.name if self.name is not None else self.urdf.name

    @property
    def is_file(self) -> bool:
        return self.urdf is not None

    def prepared(self) -> PreparedUrdf:
        """The checked working copy of the URDF (InputError for a registered robot)."""
        if self.urdf is None:
            raise InputError(f"robot {self.name!r} is a registered robot, not a URDF file")
        return _prepared(self.urdf, self.base_link, self.tool_link, self.package_path)

    def load(self):
        """The robot's kinematic model (an Arm, a UrdfArm or a UrdfRobot); cached."""
        return _load(self)

    def mjcf(self) -> mujoco.MjSpec:
        """A fresh single-arm MuJoCo spec: joints ``joint1``..``joint6``, bodies ``base``,
        ``link1``..``link6``, site ``flange`` at the robot's FK frame, actuators
        ``act1``..``act6``, keyframe ``home``."""
        if self.urdf is None:
            from . import mjcf
            return mjcf(self.name)
        from .urdf_mjcf import urdf_to_mjcf
        return urdf_to_mjcf(self.urdf, name=Path(self.urdf).stem, base_link=self.base_link,
                            tool_link=self.tool_link, package_path=self.package_path)

    def bundled_files(self) -> list[str]:
        """The bundled files (paths under models/) the robot's models come from: its MJCF or
        URDF when it is one of the package's, else none."""
        from .. import resources
        from . import model_file_of

        if self.urdf is None:
            rel = model_file_of(self.name)
            return [rel] if rel is not None else []
        try:
            return [Path(self.urdf).resolve().relative_to(resources.models_dir()).as_posix()]
        except ValueError:
            return []

    def describe(self) -> dict:
        """What ``scene check`` prints: model or file, links, IK and why."""
        from . import ik_summary

        robot = self.load()
        out: dict = {"model": self.label}
        if self.urdf is not None:
            prep = self.prepared()
            info = robot.urdf
            out.update({"urdf": str(self.urdf), "base_link": info.base_link,
                        "tool_link": info.tool_link})
            if prep.held_fixed:
                out["held_fixed"] = list(prep.held_fixed)
        out["ik"] = ik_summary(robot)
        return out


@functools.lru_cache(maxsize=32)
def _prepared(urdf: Path, base_link, tool_link, package_path) -> PreparedUrdf:
    return prepare_urdf(urdf, base_link, tool_link, package_path, meshes=False)


@functools.lru_cache(maxsize=32)
def _load(src: RobotSource):
    if src.urdf is None:
        from . import get
        return get(src.name)
    from .urdf import load_robot

    prep = src.prepared()
    return load_robot(prep.path, name=src.label, base_link=src.base_link,
                      tool_link=prep.tool_link)


__all__ = ["RobotSource"]
