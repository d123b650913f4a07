"""One check's outcome, as it appears in report.json."""
from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Check:
    """name, pass/fail, the worst value against its limit (in ``unit``) and when it occurred."""

    name: str
    passed: bool
    value: float
    limit: float
    unit: str
    worst_time_s: float | None
    detail: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


def upper_bound(name: str, values, t, limit: float, unit: str, scale: float = 1.0,
                detail: str = "") -> Check:
    """Pass when max(values) <= limit; values and limit in SI, reported times ``scale``."""
    import numpy as np

    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return Check(name, True, 0.0, limit * scale, unit, None, detail or "no samples")
    i = int(np.nanargmax(values))
    v = float(values[i])
    return Check(name, bool(v <= limit + 1e-15), v * scale, limit * scale, unit,
                 float(np.asarray(t)[i]), detail)
