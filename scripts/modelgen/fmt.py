"""How generated model files print numbers."""
from __future__ import annotations

from collections.abc import Iterable


def fmt(x: float) -> str:
    """Shortest round-trip decimal for x, '0' for |x| < 1e-15, no trailing '.0'."""
    x = float(x)
    if abs(x) < 1e-15:
        return "0"
    s = repr(x)
    return s[:-2] if s.endswith(".0") else s


def fvec(v: Iterable[float], digits: int | None = None) -> str:
    """Space-separated fmt(); ``digits`` rounds first (shapes, not kinematics)."""
    return " ".join(fmt(x if digits is None else round(float(x), digits)) for x in v)


def gfmt(x: float) -> str:
    """Six significant digits (derived physical quantities, not kinematics)."""
    return f"{float(x):.6g}"


def gvec(v: Iterable[float]) -> str:
    """Space-separated gfmt()."""
    return " ".join(gfmt(x) for x in v)
