"""Where a scene's robot comes from: a registered name (``robots.get``), a URDF file or an
OPW parameter table (``robots.opw.from_table``).

A :class:`RobotSource` gives the robot's kinematic model (``load``: what the planner plans
with) and its single-arm MuJoCo spec (``mjcf``: what the cell simulates), from the same source,
so the two are the same robot (the run checks it: ``sim/flange_check``). The MJCF of a URDF
robot is converted with :func:`~dualweld_sim.robots.urdf_mjcf.urdf_to_mjcf`; its kinematics
come from :func:`~dualweld_sim.robots.urdf.load_robot` on the prepared working copy
(:func:`~dualweld_sim.robots.description.prepare_urdf`: checked, off-chain joints held fixed).
An OPW robot's MJCF is generated from the same parameters: ``OpwArm.urdf_text()`` written to a
cache file and converted the same way.
"""
from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco

from ..errors import InputError
from .description import PreparedUrdf, prepare_urdf


@dataclass(frozen=True)
class RobotSource:
    """A robot by registered ``name``, by ``urdf`` file (absolute path) with optional base
    and tool links and the root of the package ``package://`` paths name, or by an ``opw``
    parameter table (:meth:`from_opw`; ``name`` is then the robot's label, ``where`` the
    scene key for messages)."""

    name: str | None = None
    urdf: Path | None = None
    base_link: str | None = None
    tool_link: str | None = None
    package_path: Path | None = None
    #: the scene's OPW table as sorted (key, value) pairs (lists as tuples: hashable)
    opw: tuple[tuple[str, Any], ...] | None = None
    where: str = ""

    def __post_init__(self) -> None:
        if self.opw is not None:
            if self.urdf is not None or self.name is None:
                raise ValueError("an OPW robot source has a name and no URDF file")
        elif (self.name is None) == (self.urdf is None):
            raise ValueError("a robot source is a registered name or a URDF file")

    @classmethod
    def from_opw(cls, table: dict[str, Any], where: str, name: str) -> "RobotSource":
        """An OPW robot from a scene's ``opw`` table (validated here: InputError naming
        ``where``, e.g. ``scene.toml:7: [robots] r1_opw``)."""
        from .opw import from_table

        from_table(table, where, name)  # validate now, at read
        items = tuple(sorted((k, tuple(v) if isinstance(v, list) else v)
                             for k, v in table.items()))
        return cls(name=name, opw=items, where=where)

    @property
    def label(self) -> str:
        """The registered name (an OPW robot's name), or the URDF file's name."""
        return self.name if self.name is not None else self.urdf.name

    @property
    def is_file(self) -> bool:
        return self.urdf is not None

    @property
    def is_opw(self) -> bool:
        return self.opw is not None

    @property
    def is_registered(self) -> bool:
        """A registered robot (its MJCF is a bundled model), not a file or an OPW table."""
        return self.urdf is None and self.opw is None

    def opw_table(self) -> dict[str, Any]:
        """The OPW table as the scene gave it (lists again)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self.opw}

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
        from .urdf_mjcf import urdf_to_mjcf

        if self.opw is not None:
            return urdf_to_mjcf(_opw_urdf_file(self), name=self.name)
        if self.urdf is None:
            from . import mjcf
            return mjcf(self.name)
        return urdf_to_mjcf(self.urdf, name=Path(self.urdf).stem, base_link=self.base_link,
                            tool_link=self.tool_link, package_path=self.package_path)

    def bundled_files(self) -> list[str]:
        """The bundled files (paths under models/) the robot's models come from: its MJCF or
        URDF when it is one of the package's, else none."""
        from .. import resources
        from . import model_file_of

        if self.opw is not None:
            return []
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
        if self.opw is not None:
            p = robot.opw
            out["opw"] = {k: round(float(getattr(p, k)) * 1e3, 9) for k in
                          ("a1", "a2", "b", "c1", "c2", "c3", "c4")}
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


#: where the URDFs generated from OPW tables are written (one per parameter set)
_OPW_CACHE = Path(tempfile.gettempdir()) / "dualweld_sim_opw"


def _opw_urdf_file(src: RobotSource) -> Path:
    """The OPW robot as a URDF file (``OpwArm.urdf_text``), written once per table."""
    return opw_urdf_file(src.load(), src.name)


def opw_urdf_file(arm, name: str) -> Path:
    """OPW arm ``arm`` (an ``OpwArm``) as a URDF file named ``name``.urdf, written once per
    parameter set into a cache folder (what its MuJoCo model is converted from)."""
    text = arm.urdf_text(name=name)
    key = hashlib.sha1(text.encode()).hexdigest()[:16]
    out = _OPW_CACHE / key / f"{name}.urdf"
    if not out.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f".{out.name}.{os.getpid()}")
        tmp.write_text(text)
        os.replace(tmp, out)
    return out


@functools.lru_cache(maxsize=32)
def _load(src: RobotSource):
    if src.opw is not None:
        from .opw import from_table
        return from_table(src.opw_table(), src.where, src.name)
    if src.urdf is None:
        from . import get
        return get(src.name)
    from .urdf import load_robot

    prep = src.prepared()
    return load_robot(prep.path, name=src.label, base_link=src.base_link,
                      tool_link=prep.tool_link)


__all__ = ["RobotSource"]
