"""Atomic outputs: a run writes into a staging folder and moves each finished file into place.

A run that is killed or fails before ``commit`` leaves the previous run's outputs untouched and
no partial file behind (the staging folder is removed).
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path


class StagedOutput:
    """A staging folder beside ``out_dir``; ``commit()`` moves its files over ``out_dir``'s."""

    def __init__(self, out_dir: Path):
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.stage = Path(tempfile.mkdtemp(prefix=".dualweld-", dir=self.out_dir))

    def path(self, name: str) -> Path:
        p = self.stage / name
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def commit(self) -> list[Path]:
        """Move every staged file into out_dir (each move atomic); remove the stage."""
        moved = []
        for src in sorted(self.stage.rglob("*")):
            if src.is_file():
                dst = self.out_dir / src.relative_to(self.stage)
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.replace(src, dst)
                moved.append(dst)
        shutil.rmtree(self.stage, ignore_errors=True)
        return moved

    def discard(self) -> None:
        shutil.rmtree(self.stage, ignore_errors=True)

    def __enter__(self) -> "StagedOutput":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self.stage.exists():
            self.discard()


def write_text_atomic(path: Path, text: str) -> None:
    """Write text to path through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
