"""Every module of dualweld_sim imports on its own, and the layers do not import each other.

The import graph is read with ``ast`` from the package sources: top-level and function-level
imports of dualweld_sim modules (``from ..kinematics import clik`` is an edge to the module
``kinematics.clik``; ``from ..kinematics.dh import DHChain`` an edge to ``kinematics.dh``).
"""
from __future__ import annotations

import ast
import itertools
import subprocess
import sys
from pathlib import Path

import dualweld_sim

PACKAGE_DIR = Path(dualweld_sim.__file__).resolve().parent
#: subpackages that must not reach each other in both directions (directly or through others)
LAYERS = ("kinematics", "robots", "seams")


def module_files() -> dict[str, Path]:
    """Dotted module name -> source file, for every module of the package."""
    out = {}
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        parts = path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imported(name: str, path: Path, node: ast.AST, modules: dict[str, Path]) -> list[str]:
    """The package modules one import statement of module ``name`` (file ``path``) names."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name in modules]
    if not isinstance(node, ast.ImportFrom):
        return []
    if node.level:
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1])
        base = f"{base}.{node.module}" if node.module else base
    else:
        base = node.module or ""
    if base not in modules:
        return []
    return [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]


def _with_packages(module: str, importer: str) -> set[str]:
    """The module and the packages above it that importing it runs (their ``__init__``), less
    the importer's own packages (already being imported when the importer runs)."""
    parts = module.split(".")
    own = {".".join(importer.split(".")[:i]) for i in range(1, importer.count(".") + 1)}
    return {".".join(parts[:i]) for i in range(2, len(parts) + 1)} - own


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports anywhere in its source (and, for each, the
    packages above it that the import runs)."""
    modules = module_files()
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        graph[name] = {p for node in ast.walk(tree) for m in _imported(name, path, node, modules)
                       for p in _with_packages(m, name) if p != name}
    return graph


def subpackage(module: str) -> str:
    """The first component below dualweld_sim (a subpackage or a top-level module)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def reachable(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """Node -> every node reachable from it by one or more edges."""
    out = {}
    for start in graph:
        seen: set[str] = set()
        todo = list(graph[start])
        while todo:
            node = todo.pop()
            if node not in seen:
                seen.add(node)
                todo.extend(graph.get(node, ()))
        out[start] = seen
    return out


def subpackage_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for mod, deps in graph.items():
        out.setdefault(subpackage(mod), set()).update(
            subpackage(d) for d in deps if subpackage(d) != subpackage(mod))
    return out


def test_graph_reader_sees_relative_and_function_level_imports():
    g = import_graph()
    assert "dualweld_sim.kinematics.dh" in g["dualweld_sim.robots.fdv8"]       # from ..x.y import
    assert "dualweld_sim.kinematics.branches" in g["dualweld_sim.kinematics.dls"]  # from . import
    assert "dualweld_sim.sim.mesh_workpiece" in g["dualweld_sim.seams.from_scene"]  # in a function
    assert "dualweld_sim.robots.urdf" in g["dualweld_sim.robots"]                # in a function
    assert "dualweld_sim.sim" in g["dualweld_sim.seams.from_scene"]   # the package's __init__ too
    assert "dualweld_sim.kinematics" not in g["dualweld_sim.kinematics.dls"]  # not its own


def test_layers_do_not_import_each_other():
    """Not even through other subpackages (seams -> sim -> robots counts as seams -> robots)."""
    reach = reachable(subpackage_graph(import_graph()))
    both_ways = [(a, b) for a, b in itertools.combinations(LAYERS, 2)
                 if b in reach.get(a, ()) and a in reach.get(b, ())]
    assert both_ways == []


def test_no_module_cycle_through_the_layers():
    graph = import_graph()
    reach = reachable(graph)
    in_cycle = sorted(m for m in graph if subpackage(m) in LAYERS and m in reach[m])
    assert in_cycle == []


def test_kinematics_does_not_import_robots():
    graph = import_graph()
    edges = sorted((m, d) for m, deps in graph.items() for d in deps
                   if subpackage(m) == "kinematics" and subpackage(d) == "robots")
    assert edges == []


def test_every_module_imports_first_in_a_fresh_interpreter():
    """Each module imported with no dualweld_sim module loaded before it (third-party modules
    stay loaded between them, which does not change the package's own import order)."""
    code = (
        "import importlib, sys\n"
        "failed = []\n"
        f"for name in {sorted(module_files())!r}:\n"
        "    for m in [m for m in sys.modules if m == 'dualweld_sim'"
        " or m.startswith('dualweld_sim.')]:\n"
        "        del sys.modules[m]\n"
        "    try:\n"
        "        importlib.import_module(name)\n"
        "    except Exception as exc:\n"
        "        failed.append(f'{name}: {type(exc).__name__}: {exc}')\n"
        "print('\\n'.join(failed))\n"
        "sys.exit(1 if failed else 0)\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=PACKAGE_DIR.parent, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr


def test_no_import_cycle_anywhere_in_the_package():
    """No module of the package reaches itself through the imports (function-level ones and
    the package ``__init__`` each import runs included)."""
    graph = import_graph()
    reach = reachable(graph)
    in_cycle = sorted(m for m in graph if m in reach[m])
    assert in_cycle == []


def test_no_subpackage_cycle():
    """The subpackages (and top-level modules) form layers: none reaches itself."""
    reach = reachable(subpackage_graph(import_graph()))
    assert sorted(s for s, r in reach.items() if s in r) == []


def test_the_pipeline_names_no_cell():
    """pipeline.py, scene.py, scene_command.py, outputs.py and report/ loop over the cell-kind interface:
    they import no module of a concrete cell."""
    graph = import_graph()
    generic = [m for m in graph if m in ("dualweld_sim.pipeline", "dualweld_sim.scene",
                                         "dualweld_sim.scene_command", "dualweld_sim.outputs")
               or m.startswith("dualweld_sim.report")]
    named = sorted((m, d) for m in generic for d in graph[m]
                   if d.startswith("dualweld_sim.cells.") and d != "dualweld_sim.cells.base")
    assert named == []
