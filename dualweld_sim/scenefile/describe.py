"""Plain-number pieces of what ``scene check`` prints (mm, deg, s)."""
from __future__ import annotations

import numpy as np


def pose(T: np.ndarray) -> dict:
    """A 4x4 pose as xyz (mm) and the rotation matrix rounded for reading."""
    return {"xyz_mm": [round(float(v) * 1e3, 4) for v in T[:3, 3]],
            "R": [[round(float(v), 6) + 0.0 for v in row] for row in T[:3, :3]]}
