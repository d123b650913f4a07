"""Where the bundled files are: the robot and workpiece models, the bundled scenes and their data.

The only module that knows these places; every other one asks it. Two layouts, the same shape:

- an installed package (``pip install .``): package data under ``dualweld_sim/data/models/`` and
  ``dualweld_sim/data/scenes/`` (pyproject.toml maps the repository's top-level ``models/`` and
  ``scenes/`` folders there);
- a source checkout (``PYTHONPATH`` or ``pip install -e .``): the checkout's top-level ``models/``
  and ``scenes/``, next to the ``dualweld_sim/`` package and ``pyproject.toml``.

In both, ``scenes/`` and ``models/`` sit side by side, so a bundled scene's relative paths
(``zhang2012_calibration.csv``, ``../models/workpieces/tee_main.stl``) resolve the same way. The
package root is found through ``importlib.resources``; files are returned as real paths (MuJoCo,
trimesh and the TOML reader open them by name), so a zipped install is refused with one message.

A missing bundled file raises :class:`MissingResourceError` (an InputError, exit 2) that says
what to do: reinstall the package, or in a checkout run the generator that writes it.
"""
from __future__ import annotations

import importlib.resources
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from .errors import InputError

PACKAGE = "dualweld_sim"
#: folder of the package data inside the installed package
DATA = "data"
MODELS = "models"
SCENES = "scenes"
#: the scene ``dualweld run`` takes without a SCENE argument (a bundled scene name)
DEFAULT_SCENE_NAME = "zhang2012_seam2"
#: the script (under scripts/ of a checkout) that writes each models/ sub-folder
_GENERATORS = {
    "zhang2012_arm": "gen_models.py",
    "fdv8": "gen_fdv8.py",
    "rotary_positioner": "gen_fdv8.py",
    "tilt_rotate_positioner": "gen_fdv8.py",
    "ur5e": "gen_urdf.py",
    "workpieces": "gen_workpieces.py",
}


class MissingResourceError(InputError):
    """A bundled file (model, scene or scene data) is not where the package expects it."""


@dataclass(frozen=True)
class BundledScene:
    """One bundled scene file: ``name`` is its file name without ``.toml`` (what ``dualweld run
    NAME`` takes); ``cell`` and ``description`` are read from its ``[scene]`` table."""

    name: str
    path: Path
    cell: str
    description: str


def _package_dir() -> Path:
    """The imported ``dualweld_sim`` package folder (a real directory)."""
    root = importlib.resources.files(PACKAGE)
    if not isinstance(root, Path):
        raise MissingResourceError(
            f"{PACKAGE} is installed as an archive ({root}); its models and scenes must be files "
            "on disk: reinstall it as a plain (unzipped) package")
    return root


def _checkout_root() -> Path | None:
    """The source checkout the package is imported from, or None for an installed package."""
    pkg = _package_dir()
    if (pkg / DATA).is_dir():
        return None
    root = pkg.parent
    return root if (root / "pyproject.toml").is_file() else None


def _data_dir(kind: str) -> Path:
    """``models`` or ``scenes``: the installed package data, else the checkout's top-level folder."""
    pkg = _package_dir()
    installed = pkg / DATA / kind
    if installed.is_dir():
        return installed
    root = _checkout_root()
    if root is not None and (root / kind).is_dir():
        return root / kind
    raise MissingResourceError(
        f"the bundled {kind} folder is missing (looked in {installed}"
        + (f" and {root / kind}" if root is not None else "")
        + f"): the {PACKAGE} installation is broken; reinstall it")


def models_dir() -> Path:
    """The folder of the bundled models (``zhang2012_arm/``, ``fdv8/``, ``workpieces/``, ...)."""
    return _data_dir(MODELS)


def scenes_dir() -> Path:
    """The folder of the bundled scene files and their calibration CSVs."""
    return _data_dir(SCENES)


def _relative_parts(relpath: str) -> tuple[str, ...] | None:
    """The parts of a relative POSIX path without '.', or None for an absolute or empty one."""
    p = PurePosixPath(relpath)
    if not relpath or p.is_absolute() or "\\" in relpath:
        return None
    return tuple(part for part in p.parts if part != ".")


def _missing_model_message(relpath: str, path: Path) -> str:
    root = _checkout_root()
    if root is None:
        return (f"bundled model {relpath} is missing from the installed package ({path}): the "
                f"{PACKAGE} installation is broken; reinstall it")
    folder = PurePosixPath(relpath).parts[0]
    script = "gen_urdf.py" if relpath.endswith(".urdf") else _GENERATORS.get(folder)
    how = (f"generate it with python scripts/{script}" if script is not None and
           (root / "scripts" / script).is_file() else "restore it from the repository")
    return f"bundled model models/{relpath} is missing from the checkout {root}; {how}"


def model_file(relpath: str) -> Path:
    """A bundled model file by its path under models/ (``"zhang2012_arm/zhang2012_arm.xml"``).

    MissingResourceError (exit 2) when it is not there, saying how to get it back.
    """
    parts = _relative_parts(relpath)
    if not parts or ".." in parts:
        raise InputError(f"model path {relpath!r} must be relative to the models folder, "
                         "without '..'")
    path = models_dir().joinpath(*parts)
    if not path.is_file():
        raise MissingResourceError(_missing_model_message("/".join(parts), path))
    return path


def bundled_scene(name: str) -> Path | None:
    """The bundled scene file of ``name`` (its file name without ``.toml``, e.g.
    ``"zhang2012_seam1"``), or None when no bundled scene has that name."""
    if not name or name != Path(name).name or name in (".", "..") or name.endswith(".toml"):
        return None
    path = scenes_dir() / f"{name}.toml"
    return path if path.is_file() else None


def _scene_table(path: Path) -> dict:
    """The ``[scene]`` table of a bundled scene file ({} if it has none)."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise MissingResourceError(f"bundled scene {path} cannot be read ({exc}): the "
                                   f"{PACKAGE} installation is broken; reinstall it") from None
    table = data.get("scene", {})
    return table if isinstance(table, dict) else {}


def bundled_scenes() -> list[BundledScene]:
    """Every bundled scene, sorted by name (only each file's ``[scene]`` table is read)."""
    out = []
    for path in sorted(scenes_dir().glob("*.toml")):
        table = _scene_table(path)
        out.append(BundledScene(name=path.stem, path=path,
                                cell=str(table.get("cell", "zhang2012")),
                                description=str(table.get("description", ""))))
    return out


def default_scene() -> Path:
    """The scene ``dualweld run`` takes without a SCENE argument (Zhang & Ouyang seam 2)."""
    path = bundled_scene(DEFAULT_SCENE_NAME)
    if path is None:
        raise MissingResourceError(
            f"the default scene {DEFAULT_SCENE_NAME}.toml is missing from {scenes_dir()}: the "
            f"{PACKAGE} installation is broken; reinstall it")
    return path


def bundled_data_file(relpath: str) -> Path | None:
    """A bundled file named by its path relative to the bundled scenes' folder, or None.

    For a scene copied out of the package whose relative paths no longer resolve:
    ``"zhang2012_calibration.csv"`` is the calibration CSV next to the bundled scenes,
    ``"../models/workpieces/tee_main.stl"`` a bundled mesh. Only files inside the bundled scenes
    or models folders are returned (never anything the path would reach beyond them).
    """
    parts = _relative_parts(relpath)
    if not parts:
        return None
    scenes = scenes_dir()
    path = Path(os.path.normpath(scenes.joinpath(*parts)))
    for folder in (scenes, models_dir()):
        if path.is_relative_to(folder) and path != folder:
            return path if path.is_file() else None
    return None


__all__ = ["BundledScene", "DEFAULT_SCENE_NAME", "MissingResourceError", "bundled_data_file",
           "bundled_scene", "bundled_scenes", "default_scene", "model_file", "models_dir",
           "scenes_dir"]
