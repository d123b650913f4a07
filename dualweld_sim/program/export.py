"""Build a run's program description once and render it in every dialect the run asks for."""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from . import registry
from .description import ProgramDescription, build
from .runinfo import RunData


def dialects_for(run: RunData) -> list[str]:
    """The dialects of the run's ``[export]`` that can program its cell."""
    out = []
    for name in run.info["export"]["dialects"]:
        if run.cell in registry.get(name).cells:
            out.append(name)
    return out


def render(run: RunData) -> tuple[ProgramDescription, dict[str, dict[str, str]]]:
    """The description and, per dialect, its files' names and texts."""
    desc = build(run)
    return desc, {name: registry.get(name).render(desc) for name in dialects_for(run)}


def write_programs(run: RunData, path_for: Callable[[str], Path]) -> dict[str, list[Path]]:
    """Write every dialect's files to ``path_for("<folder>/<file>")``; the paths per dialect."""
    _, texts = render(run)
    out: dict[str, list[Path]] = {}
    for name, files in texts.items():
        d = registry.get(name)
        out[name] = []
        for fname, text in files.items():
            p = path_for(f"{d.folder}/{fname}")
            p.parent.mkdir(parents=True, exist_ok=True)
            with open(p, "w", encoding="utf-8", newline="\n") as f:
                f.write(text)
            out[name].append(p)
    return out
