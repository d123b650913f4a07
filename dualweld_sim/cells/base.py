"""What a cell kind is: the hooks a run needs, and nothing the pipeline has to know about it.

A cell kind (two arms, one robot and a positioner, ...) reads its own scene tables, resolves
them into the task its planner takes, builds its MuJoCo model, names its joints, plans, adds
its own metrics and plots, and describes itself for ``scene check``. ``pipeline.run`` and
``scene check`` loop over this interface and never name a concrete cell; a new kind is one
folder under ``cells/`` that registers a :class:`CellKind`.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import mujoco
import numpy as np

from ..checks.evaluate import PassData
from ..planning.plan import Plan
from ..scenefile.envelope import Envelope
from ..scenefile.reader import SceneReader

#: progress lines to the user (stderr, or nowhere)
Say = Callable[[str], None]


@dataclass(frozen=True)
class JointSet:
    """The cell's joints in plan order: names (``robot/jointK``), limits (rad, rad/s) and the
    acceleration limits of the scene (rad/s^2), each (n,)."""

    names: list[str]
    lower: np.ndarray
    upper: np.ndarray
    max_speed: np.ndarray
    max_accel: np.ndarray
    #: what each robot does, for plot titles ("torch robot")
    roles: Mapping[str, str] = field(default_factory=dict)

    def robots(self) -> list[str]:
        """The robots in joint order (the names' prefixes, each once)."""
        return list(dict.fromkeys(n.split("/")[0] for n in self.names))

    def columns(self, robot: str) -> list[int]:
        """Joint columns of ``robot``."""
        return [k for k, n in enumerate(self.names) if n.split("/")[0] == robot]

    def table(self) -> list[dict]:
        """report.json's ``joints``: name, robot, index and limits (deg, deg/s)."""
        out = []
        for k, name in enumerate(self.names):
            robot, j = name.split("/")
            out.append({"name": name, "robot": robot, "index": int(j.removeprefix("joint")),
                        "lower_deg": float(np.rad2deg(self.lower[k])),
                        "upper_deg": float(np.rad2deg(self.upper[k])),
                        "max_speed_deg_s": float(np.rad2deg(self.max_speed[k]))})
        return out


@dataclass(frozen=True)
class CellModel:
    """The MuJoCo model of a cell: the spec (saved as model.xml) and the compiled model."""

    spec: mujoco.MjSpec
    model: mujoco.MjModel


@dataclass(frozen=True)
class Analysis:
    """A cell's own results beside the common checks: metrics added to report.json's
    ``metrics``, report sections (e.g. ``frames``), timings (s) and what its plots need."""

    metrics: dict[str, Any] = field(default_factory=dict)
    sections: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    plot_data: Any = None
    #: lines for report.md's run information
    info: dict[str, str] = field(default_factory=dict)


class PlotTarget(Protocol):
    """Where plots go: ``path("plots/x.png")`` gives a writable path in the staged outputs."""

    def path(self, name: str) -> Path: ...


class CellKind(Protocol):
    """One kind of welding cell. ``name`` is what ``[scene] cell`` says; ``tables`` maps each of
    the cell's own scene tables to its keys (the envelope's tables are shared)."""

    name: str
    summary: str
    tables: Mapping[str, set[str]]

    def accelerations(self, r: SceneReader) -> tuple[int, list[float]]:
        """How many entries ``[motion] max_accel_deg_s2`` has and their defaults (deg/s^2)."""

    def read(self, r: SceneReader, env: Envelope) -> Any:
        """Validate the cell's own tables (nothing loaded or computed yet)."""

    def resolve(self, read: Any) -> Any:
        """The task the planner takes, with calibration, meshes and seams resolved."""

    def model_files(self, task: Any) -> list[str]:
        """The bundled model files the cell's model is built from (paths under models/, as
        ``resources.model_file`` takes them)."""

    def build_model(self, task: Any) -> CellModel:
        """The cell's MuJoCo model."""

    def joints(self, task: Any) -> JointSet:
        """The joints of the plan, in order."""

    def plan(self, task: Any, model: mujoco.MjModel, say: Say) -> Plan:
        """Plan the pass (a failure is returned in the plan, not raised)."""

    def analyse(self, task: Any, plan: Plan, pd: PassData, say: Say) -> Analysis:
        """The cell's own metrics and report sections for a planned and simulated pass."""

    def plots(self, task: Any, plan: Plan, pd: PassData, analysis: Analysis,
              out: PlotTarget) -> None:
        """The cell's own plots (the joint plots of every robot are drawn for every cell)."""

    def describe(self, task: Any) -> dict:
        """What ``scene check`` prints of the cell: robots, frames, workpiece, seam (mm, deg)."""
