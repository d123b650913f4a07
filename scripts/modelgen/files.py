"""Writing a set of generated files."""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path


def write_files(out: Path, files: Mapping[str, str]) -> list[Path]:
    """Write each text under ``out / relative path`` (UTF-8, folders made); returns the paths
    in the mapping's order."""
    paths = []
    for rel, text in files.items():
        path = out / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        paths.append(path)
    return paths


def stale_files(out: Path, files: Mapping[str, str]) -> list[str]:
    """The relative paths whose file under ``out`` is missing or differs from its text."""
    return [rel for rel, text in files.items()
            if not (out / rel).is_file() or (out / rel).read_text(encoding="utf-8") != text]
