"""Scene files (TOML) -> the validated, resolved task of the scene's cell kind.

One reader for every cell: the envelope tables (``scenefile.envelope``) are read the same way
everywhere, the cell kind named by ``[scene] cell`` reads only its own tables, then resolves
them (calibration, meshes, seams). Scene content is data: nothing in it is evaluated; every
problem is an InputError naming the file, the line, the table and the key.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from . import cells
from .scenefile.envelope import SCHEMA as ENVELOPE_SCHEMA
from .scenefile.envelope import read_cell_name, read_envelope
from .scenefile.reader import SceneReader, parse_toml, read_scene_text

#: the bundled scenes' folder (the repository's scenes/)
SCENES_DIR = Path(__file__).resolve().parent.parent / "scenes"
DEFAULT_SCENE = SCENES_DIR / "zhang2012_seam2.toml"


def locate(path: str | Path | None) -> Path:
    """The scene file: ``path`` as given, else a bundled scene of that name
    (``zhang2012_seam1``), else the default scene when ``path`` is None."""
    if path is None:
        return DEFAULT_SCENE
    p = Path(path)
    if not p.exists() and p.suffix == "" and len(p.parts) == 1:
        bundled = SCENES_DIR / f"{p.name}.toml"
        if bundled.is_file():
            return bundled
    return p


def schema(kind: cells.CellKind) -> dict[str, set[str]]:
    """Every table's keys of a scene of ``kind``: the envelope's and the cell's own."""
    tables = {**ENVELOPE_SCHEMA, **kind.tables}
    return {"": set(tables), **tables}


def read(path: str | Path | None = None) -> tuple[cells.CellKind, Any]:
    """Parse and validate a scene file without resolving it: (its cell kind, what the kind
    read)."""
    p = locate(path)
    text = read_scene_text(p)
    r = SceneReader(p, parse_toml(p, text), text)
    kind = cells.get(read_cell_name(r, cells.names()))
    r.schema = schema(kind)
    r.check_keys("", r.data)
    n_accel, accel_default = kind.accelerations(r)
    env = read_envelope(r, kind.name, n_accel, accel_default)
    rd = kind.read(r, env)
    r.raise_missing()
    return kind, rd


def load(path: str | Path | None = None) -> Any:
    """Load, validate and resolve a scene file (default: the bundled seam-2 scene): the task
    of its cell kind (``cells.get(task.cell)``)."""
    kind, rd = read(path)
    return kind.resolve(rd)
