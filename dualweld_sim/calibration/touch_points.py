"""Touch-point records for the two-robot base calibration: CSV loading and validation.

A touch-point file has one header line and one row per touch point (lines starting with ``#``
and blank lines are skipped)::

    point,r1_q1_deg,...,r1_q6_deg,r2_q1_deg,...,r2_q6_deg

``r1_*`` are Robot1's six joint angles and ``r2_*`` Robot2's, in degrees, read off the joint
sensors while the two calibration tool tips touch (Zhang & Ouyang 2012, Tables 2 and 3). Inside
the package the angles are radians.

A position file (used to check the kinematics against the tables' printed tool-end positions)
has the header ``point,r1_x_mm,r1_y_mm,r1_z_mm,r2_x_mm,r2_y_mm,r2_z_mm``: the tool tip in R1 and
in R2, millimetres; inside the package, metres.

Every problem with a file raises :class:`~dualweld_sim.errors.InputError` with a one-line message
naming the file, and where it applies the line, point and column.
"""
from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError

log = logging.getLogger(__name__)

#: joint-angle columns of a touch-point file, in order (degrees)
JOINT_COLUMNS: tuple[str, ...] = tuple(f"r{r}_q{j}_deg" for r in (1, 2) for j in range(1, 7))
#: every column of a touch-point file
TOUCH_POINT_COLUMNS: tuple[str, ...] = ("point",) + JOINT_COLUMNS
#: every column of a tool-end position file (millimetres)
POSITION_COLUMNS: tuple[str, ...] = ("point",) + tuple(
    f"r{r}_{axis}_mm" for r in (1, 2) for axis in "xyz")


@dataclass(frozen=True, eq=False)
class TouchPoints:
    """Joint angles of both robots at N touch points.

    ``q_r1`` and ``q_r2`` are (N, 6) arrays in radians; ``names`` labels the rows.
    """

    names: tuple[str, ...]
    q_r1: np.ndarray
    q_r2: np.ndarray
    source: str = ""

    def __len__(self) -> int:
        return len(self.names)


@dataclass(frozen=True, eq=False)
class TouchPositions:
    """Tool-tip positions at N touch points: ``p_R1`` in frame R1, ``p_R2`` in R2, (N, 3) metres."""

    names: tuple[str, ...]
    p_R1: np.ndarray
    p_R2: np.ndarray
    source: str = ""


def _read_lines(path: Path) -> list[tuple[int, str]]:
    """(line number, text) of the non-comment, non-blank lines of a text file."""
    if not path.exists():
        raise InputError(f"{path}: file not found")
    if path.is_dir():
        raise InputError(f"{path}: is a directory, expected a CSV file")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a UTF-8 text file") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None
    lines = [(i, ln) for i, ln in enumerate(text.splitlines(), start=1)
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"{path}: file is empty (expected a header line and data rows)")
    return lines


def _read_table(path: Path, columns: tuple[str, ...]
                ) -> tuple[tuple[str, ...], np.ndarray]:
    """Point names and the numeric columns ``columns[1:]`` (N, k) of a CSV with ``columns``."""
    lines = _read_lines(path)
    rows = list(csv.reader([text for _, text in lines]))
    header = [h.strip() for h in rows[0]]
    header_line = lines[0][0]
    missing = [c for c in columns if c not in header]
    unexpected = [h for h in header if h not in columns]
    duplicated = sorted({h for h in header if header.count(h) > 1})
    problems = []
    if missing:
        problems.append("missing column(s) " + ", ".join(missing))
    if unexpected:
        problems.append("unexpected column(s) " + ", ".join(repr(h) for h in unexpected))
    if duplicated:
        problems.append("duplicated column(s) " + ", ".join(duplicated))
    if problems:
        raise InputError(f"{path}: line {header_line}: bad header: {'; '.join(problems)} "
                         f"(expected: {','.join(columns)})")
    index = [header.index(c) for c in columns]
    names: list[str] = []
    values = np.empty((len(rows) - 1, len(columns) - 1))
    for r, (row, (lineno, _)) in enumerate(zip(rows[1:], lines[1:])):
        if len(row) != len(header):
            raise InputError(f"{path}: line {lineno}: expected {len(header)} fields, "
                             f"got {len(row)}")
        name = row[index[0]].strip()
        if not name:
            raise InputError(f"{path}: line {lineno}: empty point name")
        if name in names:
            raise InputError(f"{path}: line {lineno}: point {name!r} appears twice")
        names.append(name)
        for k, (col, i) in enumerate(zip(columns[1:], index[1:])):
            cell = row[i].strip()
            where = f"{path}: line {lineno}, point {name!r}, column {col}"
            if not cell:
                raise InputError(f"{where}: empty value")
            try:
                v = float(cell)
            except ValueError:
                raise InputError(f"{where}: {cell!r} is not a number") from None
            if not math.isfinite(v):
                raise InputError(f"{where}: {cell!r} is not a finite number")
            values[r, k] = v
    if not names:
        raise InputError(f"{path}: no data rows after the header")
    return tuple(names), values


def load_touch_points(path: str | Path) -> TouchPoints:
    """Read a touch-point CSV (joint angles in degrees) into radians; InputError on bad data."""
    path = Path(path)
    names, values = _read_table(path, TOUCH_POINT_COLUMNS)
    q = np.deg2rad(values)
    log.info("%s: %d touch points (%s)", path, len(names), ", ".join(names))
    return TouchPoints(names=names, q_r1=q[:, :6], q_r2=q[:, 6:], source=str(path))


def load_positions(path: str | Path) -> TouchPositions:
    """Read a tool-end position CSV (millimetres) into metres; InputError on bad data."""
    path = Path(path)
    names, values = _read_table(path, POSITION_COLUMNS)
    p = values * 1e-3
    return TouchPositions(names=names, p_R1=p[:, :3], p_R2=p[:, 3:], source=str(path))
