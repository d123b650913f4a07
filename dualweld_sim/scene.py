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
    _check_input_cost(r, env, rd)
    return kind, rd


def load(path: str | Path | None = None) -> Any:
    """Load, validate and resolve a scene file (default: the bundled seam-2 scene): the task
    of its cell kind (``cells.get(task.cell)``). Resolving (meshes, scans, seams) runs so that
    SIGINT / SIGTERM take effect within a fraction of a second (report.atomic.interruptible);
    a pass that would exceed ``[limits] budget_s`` / ``budget_gb`` is refused (exit 2)."""
    from .report.atomic import interruptible

    kind, rd = read(path)
    task = interruptible(kind.resolve, rd)
    _check_pass_cost(_reader(rd), task)
    return task


# ----------------------------------------------------------------------------- cost (budget.py)
def _reader(rd: Any) -> SceneReader | None:
    src = getattr(rd, "source", None)
    return src if isinstance(src, SceneReader) else None


def _budget(env) -> "budget.Budget":
    from . import budget

    return budget.Budget(seconds=env.limits.budget_s, bytes=env.limits.budget_bytes)


def _where(r: SceneReader):
    """The scene file and the line of an estimate's key ("[weld] speed_mm_s = ...")."""
    def at(e) -> str:
        table, _, rest = e.key.partition("] ")
        line = r.line_of(table.lstrip("["), rest.split(" ")[0]) if rest else None
        return f"{r.path.name}:{line}" if line else r.path.name
    return at


def _check_input_cost(r: SceneReader, env, rd: Any) -> None:
    """Before resolving: the mesh parts (faces) and a scan CSV (rows) against the budget."""
    from . import budget

    holder = getattr(rd, "fields", None) or vars(getattr(rd, "scene", None) or object())
    parts = holder.get("parts") if isinstance(holder, dict) else None
    seam_read = getattr(rd, "seam_read", None) or getattr(getattr(rd, "scene", None),
                                                          "seam_read", None)
    est = []
    if parts is not None:
        for k, f in enumerate(getattr(parts, "parts", ())):
            est.append(budget.mesh_estimate(Path(f), f"[workpiece] parts = {Path(f).name}"))
    spec = getattr(seam_read, "spec", None)
    if spec is not None and spec.type == "polyline" and "csv" in spec.params:
        prm = spec.params
        est.append(budget.scan_estimate(Path(prm["csv"]), prm.get("smoothing", 0.0) > 0,
                                        prm.get("normal_smoothing", 0.0) > 0,
                                        f"[seam] csv = {Path(prm['csv']).name}"))
    budget.check(est, _budget(env), _where(r))


def _check_pass_cost(r: SceneReader | None, task: Any) -> None:
    """After resolving: planning and simulating the pass against the budget."""
    from . import budget

    duration, key, value, joints = budget.weld_duration(task)
    samples_cost = duration / task.motion.dt * joints * budget.PLAN_S_PER_SAMPLE_JOINT
    steps_cost = duration / task.timestep * budget.SIM_S_PER_STEP
    if steps_cost > samples_cost and task.timestep < 0.002:
        e = budget.pass_estimate(duration, task.motion.dt, task.timestep, joints,
                                 f"[sim] timestep_s = {task.timestep:g}",
                                 hint="simulate with a larger timestep_s")
    else:
        e = budget.pass_estimate(duration, task.motion.dt, task.timestep, joints,
                                 f"{key} = {value:g}")
    where = _where(r) if r is not None else task.path.name
    budget.check([e], _budget(task), where)
