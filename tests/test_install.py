"""The package installs whole: the wheel ships models/ and scenes/, and an installed copy runs.

``dualweld_sim.resources`` finds the bundled files in a source checkout (the top-level models/ and
scenes/) and in an installed package (dualweld_sim/data/...). The wheel tests build the real
wheel with pip (about 5 s; ``--no-build-isolation`` when this environment has the build backend,
else pip fetches it as for any ``pip install .``), install it with ``--target`` into a temporary
folder and run the installed copy there from an empty working folder, its dependencies coming
from this environment.
"""
from __future__ import annotations

import importlib.metadata
import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from dualweld_sim import resources
from dualweld_sim.cli import main
from dualweld_sim.errors import InputError

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
VERSION = PYPROJECT["project"]["version"]
#: kinds of bundled file the code opens (models, meshes, scan and calibration CSVs, scenes)
NEEDED_SUFFIXES = {".xml", ".stl", ".csv", ".toml", ".urdf"}


def _bundled_files() -> list[str]:
    """Every file the wheel must ship, as 'models/...' or 'scenes/...' (POSIX)."""
    out = []
    for kind in ("models", "scenes"):
        for p in sorted((REPO / kind).rglob("*")):
            if p.is_file() and (p.suffix in NEEDED_SUFFIXES or p.name == "README.md"):
                out.append(p.relative_to(REPO).as_posix())
    return out


def _scene_data_refs(path: Path) -> list[str]:
    """The relative file paths a scene names (calibration CSV, mesh parts, seam CSV)."""
    refs: list[str] = []

    def walk(v):
        if isinstance(v, dict):
            for x in v.values():
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)
        elif isinstance(v, str) and Path(v).suffix in (".csv", ".stl") and not Path(v).is_absolute():
            refs.append(v)

    walk(tomllib.loads(path.read_text(encoding="utf-8")))
    return refs


# --- the configuration and the layout (fast) -------------------------------------------------

def test_pyproject_lists_every_package_and_data_folder():
    """[tool.setuptools] packages is explicit (the data packages need it): it must name every
    code package and every folder of models/ and scenes/, and nothing else."""
    cfg = PYPROJECT["tool"]["setuptools"]
    code = REPO / "dualweld_sim"
    expected = {".".join(p.relative_to(REPO).parts) for p in [code, *code.rglob("*")]
                if p.is_dir() and any(p.glob("*.py"))}
    for kind in ("models", "scenes"):
        expected |= {".".join(("dualweld_sim", "data", kind) + p.relative_to(REPO / kind).parts)
                     for p in [REPO / kind, *(REPO / kind).rglob("*")] if p.is_dir()}
    listed = set(cfg["packages"])
    assert not expected - listed, (f"add to [tool.setuptools] packages in pyproject.toml: "
                                   f"{sorted(expected - listed)}")
    assert not listed - expected, f"listed but not in the tree: {sorted(listed - expected)}"
    assert cfg["package-dir"] == {"dualweld_sim.data.models": "models",
                                  "dualweld_sim.data.scenes": "scenes"}
    assert len(listed) >= 12


def test_checkout_layout_resolves_to_the_top_level_folders():
    """From a checkout (these tests' import), resources points at the repository's folders."""
    assert resources.models_dir() == REPO / "models"
    assert resources.scenes_dir() == REPO / "scenes"
    assert resources.default_scene() == REPO / "scenes" / "zhang2012_seam2.toml"
    assert resources.model_file("zhang2012_arm/zhang2012_arm.xml") == \
        REPO / "models" / "zhang2012_arm" / "zhang2012_arm.xml"
    assert resources.model_file("./fdv8//fdv8.xml") == REPO / "models" / "fdv8" / "fdv8.xml"


def test_bundled_scenes_match_the_scene_files():
    scenes = resources.bundled_scenes()
    assert [s.name for s in scenes] == sorted(p.stem for p in (REPO / "scenes").glob("*.toml"))
    by_name = {s.name: s for s in scenes}
    helix = by_name["my2019_fdv8_helix"]
    assert helix.cell == "my2019_positioner"
    assert helix.description.startswith("Helix of eq. (14)")
    assert helix.path == REPO / "scenes" / "my2019_fdv8_helix.toml"
    assert by_name["zhang2012_seam3"].cell == "zhang2012"
    for s in scenes:  # each description is the [scene] table's
        table = tomllib.loads(s.path.read_text(encoding="utf-8"))["scene"]
        assert s.description == table["description"] and s.cell == table["cell"]


@pytest.mark.parametrize("name, found", [
    ("zhang2012_seam1", True), ("fdv8_tee_saddle", True),
    ("zhang2012_seam1.toml", False), ("nope", False), ("", False), (".", False),
    ("..", False), ("../scenes/zhang2012_seam1", False), ("/zhang2012_seam1", False),
    ("zhang2012_calibration", False)])
def test_bundled_scene_by_name(name, found):
    got = resources.bundled_scene(name)
    assert (got == REPO / "scenes" / f"{name}.toml") if found else got is None


@pytest.mark.parametrize("rel, expected", [
    ("zhang2012_calibration.csv", "scenes/zhang2012_calibration.csv"),
    ("./zhang2012_calibration.csv", "scenes/zhang2012_calibration.csv"),
    ("../models/workpieces/tee_main.stl", "models/workpieces/tee_main.stl"),
    ("../models/workpieces/scan_seam.csv", "models/workpieces/scan_seam.csv"),
    ("../scenes/zhang2012_seam2.toml", "scenes/zhang2012_seam2.toml"),
    ("../models/fdv8/../ur5e/ur5e.urdf", "models/ur5e/ur5e.urdf"),
    ("../pyproject.toml", None),          # in the checkout, beside the folders: not bundled
    ("../scripts/gen_models.py", None),
    ("../models", None), ("../models/workpieces", None),
    ("../../etc/passwd", None), ("/etc/passwd", None), (str(REPO / "scenes" / "x.csv"), None),
    ("missing.csv", None), ("", None)])
def test_bundled_data_file(rel, expected):
    got = resources.bundled_data_file(rel)
    assert got == (None if expected is None else REPO / expected)


def test_every_bundled_scene_names_only_bundled_data():
    """Each relative file a bundled scene names is found by bundled_data_file (for a copy)."""
    n = 0
    for s in resources.bundled_scenes():
        for rel in _scene_data_refs(s.path):
            assert resources.bundled_data_file(rel) == (s.path.parent / rel).resolve(), rel
            n += 1
    assert n >= 10


@pytest.mark.parametrize("rel", ["/abs/fdv8.xml", "../scenes/zhang2012_seam2.toml", ""])
def test_model_file_refuses_paths_outside_models(rel):
    with pytest.raises(InputError, match="relative to the models folder"):
        resources.model_file(rel)


def _fake_tree(tmp_path: Path, installed: bool) -> Path:
    """A copy of the package's data in either layout, with fdv8/fdv8.xml missing; returns the
    fake package folder."""
    root = tmp_path / ("site-packages" if installed else "checkout")
    pkg = root / "dualweld_sim"
    data = pkg / "data" if installed else root
    pkg.mkdir(parents=True)
    for kind in ("models", "scenes"):
        shutil.copytree(REPO / kind, data / kind)
    (data / "models" / "fdv8" / "fdv8.xml").unlink()
    if not installed:
        (root / "pyproject.toml").write_text("[project]\n")
        (root / "scripts").mkdir()
        (root / "scripts" / "gen_fdv8.py").write_text("")
    return pkg


@pytest.mark.parametrize("installed", [True, False], ids=["installed", "checkout"])
def test_missing_model_says_how_to_get_it_back(tmp_path, monkeypatch, installed):
    from dualweld_sim.cells.my2019_positioner import model as positioner_cell

    pkg = _fake_tree(tmp_path, installed)
    monkeypatch.setattr(resources, "_package_dir", lambda: pkg)
    assert resources.models_dir() == (pkg / "data" / "models" if installed
                                      else pkg.parent / "models")
    with pytest.raises(resources.MissingResourceError) as err:
        positioner_cell.build_spec()
    msg = str(err.value)
    assert "fdv8/fdv8.xml" in msg
    if installed:
        assert "installation is broken; reinstall it" in msg and "scripts" not in msg
    else:
        assert msg.endswith("generate it with python scripts/gen_fdv8.py")
    assert isinstance(err.value, InputError)  # the CLI's exit 2


def test_installed_layout_without_data_is_reported_broken(tmp_path, monkeypatch):
    pkg = tmp_path / "site-packages" / "dualweld_sim"
    pkg.mkdir(parents=True)
    (tmp_path / "site-packages" / "models").mkdir()  # someone else's top-level folder: ignored
    monkeypatch.setattr(resources, "_package_dir", lambda: pkg)
    for call in (resources.models_dir, resources.bundled_scenes, resources.default_scene):
        with pytest.raises(resources.MissingResourceError, match="installation is broken"):
            call()


def test_scene_list_command(capsys):
    assert main(["scene", "list", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [d["name"] for d in listed] == [s.name for s in resources.bundled_scenes()]
    assert {d["name"]: d["cell"] for d in listed}["fdv8_tee_saddle"] == "my2019_positioner"
    assert all(Path(d["path"]).is_file() for d in listed)
    assert main(["scene", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["NAME", "CELL", "DESCRIPTION"]
    assert len(lines) == len(listed) + 1
    seam3 = next(d for d in listed if d["name"] == "zhang2012_seam3")
    row = next(ln for ln in lines if ln.startswith("zhang2012_seam3 "))
    assert row.split(None, 2) == ["zhang2012_seam3", "zhang2012", seam3["description"]]
    assert seam3["description"].startswith("Seam 3 (m = 75 deg")


def test_version_option(capsys):
    with pytest.raises(SystemExit) as ex:
        main(["--version"])
    assert ex.value.code == 0
    try:
        expected = importlib.metadata.version("dualweld_sim")
    except importlib.metadata.PackageNotFoundError:  # a source tree that was never installed
        expected = "unknown"
    assert capsys.readouterr().out == f"dualweld {expected}\n"


# --- the real wheel -------------------------------------------------------------------------

def _backend_here() -> bool:
    """Whether this environment has pyproject's build requirements (then the wheel builds
    offline with --no-build-isolation); setuptools >= 70.1 builds wheels without ``wheel``."""
    from packaging.requirements import Requirement  # a matplotlib dependency
    from packaging.version import Version

    def have(name: str) -> str | None:
        try:
            return importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            return None

    for req in map(Requirement, PYPROJECT["build-system"]["requires"]):
        found = have(req.name)
        if found is None and req.name == "wheel" and have("setuptools") is not None \
                and Version(have("setuptools")) >= Version("70.1"):
            continue
        if found is None or not req.specifier.contains(found, prereleases=True):
            return False
    return True


def _pip(*args: str, cwd: Path | None = None) -> None:
    proc = subprocess.run([sys.executable, "-m", "pip", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, f"pip {' '.join(args)} failed:\n{proc.stdout[-3000:]}\n" \
                                 f"{proc.stderr[-3000:]}"


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel pip builds from this checkout, from a copy of it less what .gitignore lists
    (so that the build leaves no build/ or *.egg-info in the checkout)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    ignore = shutil.ignore_patterns(".git", "__pycache__", "*.egg-info", ".venv", "build", "dist",
                                    "out", ".hypothesis", ".pytest_cache", "MUJOCO_LOG.TXT")
    shutil.copytree(REPO, src, ignore=ignore)
    isolation = ["--no-build-isolation"] if _backend_here() else []
    _pip("wheel", str(src), "--no-deps", "-q", "-w", str(tmp / "dist"), *isolation)
    (whl,) = (tmp / "dist").glob("dualweld_sim-*.whl")
    return whl


def test_wheel_ships_every_bundled_file_and_module(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert wheel.name == f"dualweld_sim-{VERSION}-py3-none-any.whl"
    needed = _bundled_files()
    assert len(needed) >= 30 and "models/zhang2012_arm/zhang2012_arm.xml" in needed
    missing = [f for f in needed if f"dualweld_sim/data/{f}" not in names]
    assert missing == []
    modules = [p.relative_to(REPO).as_posix() for p in (REPO / "dualweld_sim").rglob("*.py")]
    assert [m for m in modules if m not in names] == []
    # every file a bundled scene names, and every model the code opens
    for scene in (REPO / "scenes").glob("*.toml"):
        for rel in _scene_data_refs(scene):
            target = (Path("scenes") / rel).as_posix()
            target = os.path.normpath(target).replace(os.sep, "/")
            assert f"dualweld_sim/data/{target}" in names, (scene.name, rel)
    from dualweld_sim.cells.my2019_positioner import model as positioner_cell
    from dualweld_sim.cells.zhang2012 import model as zhang_cell

    for rel in (zhang_cell.ARM_MODEL, positioner_cell.ARM_MODEL, positioner_cell.POSITIONER_MODEL,
                positioner_cell.TILT_ROTATE_MODEL, "ur5e/ur5e.urdf",
                "zhang2012_arm/zhang2012_arm.urdf"):
        assert f"dualweld_sim/data/models/{rel}" in names, rel
    # nothing outside the package and its metadata (no top-level models/ in site-packages)
    assert {n.split("/")[0] for n in names} == {"dualweld_sim", f"dualweld_sim-{VERSION}.dist-info"}


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """The wheel installed with ``pip install --no-deps --target``: the folder to put first on
    PYTHONPATH."""
    target = tmp_path_factory.mktemp("target")
    _pip("install", "--no-deps", "--no-compile", "-q", "--target", str(target), str(wheel))
    return target


def _run_installed(target: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(PYTHONPATH=str(target), MUJOCO_GL=env.get("MUJOCO_GL", "egl"))
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)


def test_installed_copy_finds_its_own_data(installed, tmp_path):
    probe = ("import json, dualweld_sim, dualweld_sim.resources as r; print(json.dumps("
             "{'file': dualweld_sim.__file__, 'version': dualweld_sim.__version__, "
             "'models': str(r.models_dir()), 'default': str(r.default_scene()), "
             "'arm': str(r.model_file('zhang2012_arm/zhang2012_arm.xml')), "
             "'mesh': str(r.bundled_data_file('../models/workpieces/tee_main.stl')), "
             "'scenes': [s.name for s in r.bundled_scenes()]}))")
    proc = _run_installed(installed, tmp_path, "-c", probe)
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    data = installed / "dualweld_sim" / "data"
    assert Path(got["file"]) == installed / "dualweld_sim" / "__init__.py"
    assert got["version"] == VERSION
    assert Path(got["models"]) == data / "models"
    assert Path(got["default"]) == data / "scenes" / "zhang2012_seam2.toml"
    assert Path(got["arm"]) == data / "models" / "zhang2012_arm" / "zhang2012_arm.xml"
    assert Path(got["mesh"]) == data / "models" / "workpieces" / "tee_main.stl"
    assert got["scenes"] == sorted(p.stem for p in (REPO / "scenes").glob("*.toml"))
    proc = _run_installed(installed, tmp_path, "-m", "dualweld_sim.cli", "--version")
    assert (proc.returncode, proc.stdout) == (0, f"dualweld {VERSION}\n")


def test_installed_copy_runs_a_bundled_scene_in_an_empty_folder(installed, tmp_path):
    """The installed seam-2 scene (its calibration CSV and the arm model from the installed
    data) plans and simulates to the very samples the checkout gives."""
    work = tmp_path / "empty"
    work.mkdir()
    scene = installed / "dualweld_sim" / "data" / "scenes" / "zhang2012_seam2.toml"
    proc = _run_installed(installed, work, "-m", "dualweld_sim.cli", "run", str(scene),
                          "--no-video", "--no-plots", "--out", "o")
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert proc.stdout.startswith("zhang2012_seam2: PASSED")
    report = json.loads((work / "o" / "report.json").read_text())
    assert report["passed"] is True
    assert sorted(p.name for p in work.iterdir()) == ["o"]
    ref = tmp_path / "ref"
    assert main(["run", str(REPO / "scenes" / "zhang2012_seam2.toml"), "--no-video",
                 "--no-plots", "--out", str(ref)]) == 0
    assert (work / "o" / "trajectory.csv").read_bytes() == (ref / "trajectory.csv").read_bytes()


def test_installed_copy_runs_the_default_scene(installed, tmp_path):
    proc = _run_installed(installed, tmp_path, "-m", "dualweld_sim.cli", "run", "--no-video",
                          "--no-plots", "--out", "o")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("zhang2012_seam2: PASSED")
