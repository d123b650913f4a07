"""Where the bundled files are: the models and the bundled scenes with their data.

(Placeholder until the package-data change lands: the repository's folders.)
"""
from __future__ import annotations

from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent


def bundled_data_file(relpath: str) -> Path | None:
    """A bundled file by its path relative to the bundled scenes' folder, or None."""
    try:
        p = (_ROOT / "scenes" / relpath).resolve()
    except (OSError, ValueError):
        return None
    if _ROOT not in p.parents or not p.is_file():
        return None
    return p
