"""What the readers make of a program, in the reader's own terms (nothing here is shared with
the writer's ``program.description``): the tasks, their moves with targets, speeds, zones and
arc state, each with the file and line it came from. SI units, radians.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError


class ProgramError(InputError):
    """A malformed program: the message starts with ``file:line``."""


def fail(where: str, msg: str) -> ProgramError:
    return ProgramError(f"{where}: {msg}")


@dataclass(frozen=True)
class ReadTarget:
    """A target as the controller reads it: a TCP pose (4, 4) in the move's frame, or joints
    (6,) rad; the branch bits it names (behind, under, wrist; ``program.conf``), the quadrant
    (ABB cf1/cf4/cf6: axis index -> quadrant) or sign (KUKA Turn: axis index -> negative)
    constraints, and the external axes (k,) rad."""

    pose: np.ndarray | None = None
    joints: np.ndarray | None = None
    bits: tuple[int, int, int] | None = None
    quadrants: dict[int, int] = field(default_factory=dict)
    negative: dict[int, bool] = field(default_factory=dict)
    ext: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass(frozen=True)
class ReadWeave:
    """A weave as the program gives it: shape name, amplitude (m, half the width), wavelength
    (m), dwell lengths left / centre / right (m); ``active`` the controller weaves (RAPID's
    \\Weave), else it is a record of the schedule (KRL's ARCDAT_T)."""

    shape: str
    amplitude: float
    wavelength: float
    dwell_left: float
    dwell_centre: float
    dwell_right: float
    active: bool = False


@dataclass(frozen=True)
class ReadArc:
    """Process data as the program gives it: weld speed (m/s), current (A), voltage (V), wire
    feed (m/s) (0 where the program leaves them to the power source), start and crater dwell
    (s), weave (None: no weaving); ``where`` the data's declaration."""

    speed: float
    current: float
    voltage: float
    wire_feed: float
    start_dwell: float
    crater_dwell: float
    weave: ReadWeave | None
    where: str = ""
    #: whether the dialect records the weave with the schedule (KRL); RAPID names a weave only
    #: where it switches weaving on
    weave_records: bool = True


@dataclass(frozen=True)
class ReadMove:
    """One motion instruction: kind "joint" | "linear" | "circular"; ``speed`` m/s of the TCP
    (``v_ori`` rad/s), ``time`` s (a joint move's \\T) or None, ``axis_percent`` (vel %, acc %)
    of a PTP; ``stop`` a stop point at the end; ``weld`` the arc burns during the move;
    ``ident`` its \\ID (synchronized moves) or None; ``where`` "file:line"; ``arc`` the
    process data it names (:class:`ReadArc`, on the moves of a weld and the move into it) and
    ``dwell_after`` s at rest, arc on, after the move; ``zone`` the fly-by zone's radius (m,
    0 at a stop point) within which the path blends into the next move's."""

    kind: str
    to: ReadTarget
    where: str
    via: ReadTarget | None = None
    speed: float = 0.0
    v_ori: float = np.inf
    time: float | None = None
    axis_percent: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
    stop: bool = True
    weld: bool = False
    ident: int | None = None
    arc: "ReadArc | None" = None
    dwell_after: float = 0.0
    zone: float = 0.0


@dataclass(frozen=True)
class ReadTask:
    """A task's moves, its tool (flange -> TCP, 4x4) and work object (user frame, 4x4, and the
    mechanical unit that moves it, "" for none)."""

    name: str
    moves: tuple[ReadMove, ...]
    tool: np.ndarray
    wobj_uframe: np.ndarray
    wobj_unit: str
    path_accel: float
    file: str


@dataclass(frozen=True)
class ReadProgram:
    """A program read back: its dialect and tasks (the torch task first)."""

    dialect: str
    tasks: tuple[ReadTask, ...]
