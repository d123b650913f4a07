"""CSV tables of a run: trajectory.csv, sim.csv (joint angles, rad) and seam.csv (work_frame)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _write(path: Path, header: list[str], rows: np.ndarray, fmt: str) -> None:
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(",".join(header) + "\n")
        np.savetxt(f, rows, fmt=fmt, delimiter=",")


def write_joint_table(path: Path, t: np.ndarray, q: np.ndarray, names: list[str]) -> None:
    """``t`` then one column per joint (model names), radians, one row per sample."""
    _write(path, ["t"] + list(names), np.column_stack([t, q]), "%.10g")


def write_seam_table(path: Path, t: np.ndarray, p: np.ndarray, n: np.ndarray,
                     tangent: np.ndarray) -> None:
    """``t,x,y,z,nx,ny,nz,tx,ty,tz`` per welding sample: seam point (m), normal, tangent."""
    _write(path, ["t", "x", "y", "z", "nx", "ny", "nz", "tx", "ty", "tz"],
           np.column_stack([t, p, n, tangent]), "%.10g")
