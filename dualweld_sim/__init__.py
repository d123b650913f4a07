"""dualweld_sim: offline programming and simulation of coordinated robotic arc welding."""
from __future__ import annotations


def __getattr__(name: str) -> str:
    """``__version__``: the installed distribution's version (importlib.metadata), looked up on
    first use so that ``import dualweld_sim`` stays cheap; "unknown" when the package is imported
    from a source tree that was never installed."""
    if name != "__version__":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        value = version(__name__)
    except PackageNotFoundError:
        value = "unknown"
    globals()["__version__"] = value
    return value
