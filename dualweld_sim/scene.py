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

def locate(path: str | Path | None) -> Path:
    """The scene file: ``path`` as given, else the bundled scene of that name
    (``zhang2012_seam1``); the default scene (Zhang & Ouyang seam 2) when ``path`` is None.
    A bare name that is neither is refused with the nearest bundled names."""
    from . import resources

    if path is None:
        return resources.default_scene()
    p = Path(path)
    if p.exists() or p.suffix or len(p.parts) != 1:
        return p
    bundled = resources.bundled_scene(p.name)
    if bundled is not None:
        return bundled
    import difflib

    from .errors import InputError

    names = [b.name for b in resources.bundled_scenes()]
    near = difflib.get_close_matches(p.name, names, n=3)
    hint = f"; did you mean {', '.join(near)}?" if near else ""
    raise InputError(f"scene {p.name!r}: no such file, nor a bundled scene{hint} "
                     "(dualweld scene list shows them)")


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
    env = read_envelope(r, n_accel, accel_default)
    rd = kind.read(r, env)
    r.raise_missing()
    return kind, rd


def load(path: str | Path | None = None) -> Any:
    """Load, validate and resolve a scene file (default: the bundled seam-2 scene): the task
    of its cell kind (``cells.get(task.cell)``)."""
    kind, rd = read(path)
    return kind.resolve(rd)
