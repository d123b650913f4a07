"""The cases of a grid or Monte Carlo sweep, each resolved into a scene TOML of its own.

A case's scene is the base scene's data with the sweep's ``[set]`` keys, the case's varied
values and ``[output] video = false`` / ``plots`` applied, its file names made to resolve from
``cases/<id>/`` (``scenetoml.absolute_paths``), written by ``scenetoml.dumps``. The case id is
the hash of that text (``scenetoml.digest``): the same scene is the same case, in any order, on
any worker. Draws come from ``numpy.random.default_rng(seed)``, case by case, key by key in the
file's order, so a sweep file always gives the same cases.
"""
from __future__ import annotations

import copy
import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from . import scenetoml
from .spec import SweepSpec, Vary

#: decimals kept of a drawn value (in the key's own unit: 1e-6 mm, 1e-6 deg)
DECIMALS = 6
#: keys the scene can give as a calibration instead: (calibration key, keys it replaces)
_DERIVED_BASE_FRAME = ("robots.T_R1_R2_xyz_mm", "robots.T_R1_R2_rpy_deg")


@dataclass(frozen=True)
class Case:
    """One case: its index in the sweep, its id (hash of ``text``), the varied values (key ->
    value, the scene's units) and the resolved scene's TOML text."""

    index: int
    id: str
    values: dict[str, Any]
    text: str


def base_scene_path(spec: SweepSpec) -> Path:
    """The base scene file: a file relative to the sweep file, else a path or bundled name."""
    from .. import scene

    rel = spec.path.parent / spec.scene
    if rel.is_file():
        return rel.resolve()
    return scene.locate(spec.scene).resolve()


def base_data(spec: SweepSpec) -> tuple[Path, dict]:
    """(base scene file, its data with paths fixed, [set] applied, output off, the base frame
    given as a pose when the sweep sets or varies it on a calibrated scene)."""
    path = base_scene_path(spec)
    data = scenetoml.absolute_paths(scenetoml.read(path), path.parent)
    touched = set(spec.fixed) | {v.key for v in spec.vary}
    if touched & set(_DERIVED_BASE_FRAME) and scenetoml.get(data, "robots.calibration"):
        data = _base_frame_as_pose(path, data)
    for k, v in spec.fixed.items():
        scenetoml.put(data, k, v)
    scenetoml.put(data, "output.video", False)
    scenetoml.put(data, "output.plots", bool(spec.plots))
    return path, data


def _base_frame_as_pose(path: Path, data: dict) -> dict:
    """The calibrated T_R1_R2 of the base scene as ``T_R1_R2_xyz_mm`` / ``_rpy_deg`` (the
    calibration and its tools dropped), so that a sweep can perturb it."""
    from scipy.spatial.transform import Rotation

    from .. import scene

    sc = scene.load(path)
    T = np.asarray(sc.T_R1_R2)
    out = copy.deepcopy(data)
    for k in ("robots.calibration", "robots.tool1_mm", "robots.tool2_mm"):
        scenetoml.drop(out, k)
    scenetoml.put(out, "robots.T_R1_R2_xyz_mm", [round(float(x) * 1e3, 9) for x in T[:3, 3]])
    rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz", degrees=True)
    scenetoml.put(out, "robots.T_R1_R2_rpy_deg", [round(float(x), 9) for x in rpy])
    return out


def _round(x: float) -> float:
    return round(float(x), DECIMALS) + 0.0


def _draw(v: Vary, base: Any, rng: np.random.Generator) -> Any:
    if v.mode == "values":
        return v.params[int(rng.integers(len(v.params)))]
    if v.mode == "uniform":
        lo, hi = v.params
        if isinstance(lo, list):
            return [_round(rng.uniform(a, b)) for a, b in zip(lo, hi)]
        return _round(rng.uniform(lo, hi))
    sig = v.params
    if isinstance(base, list):
        s = sig if isinstance(sig, list) else [sig] * len(base)
        return [_round(b + rng.normal(0.0, si)) for b, si in zip(base, s)]
    return _round(base + rng.normal(0.0, sig))


def _base_value(v: Vary, data: dict) -> Any:
    """The value a varied key is drawn about: the base scene's, or for a sigma the base scene
    leaves out (an error key such as ``robots.T_R1_R2_error_xyz_mm``, zero by default) zero,
    shaped as the sigma (a list of sigmas: a list of zeros)."""
    base = scenetoml.get(data, v.key)
    if base is None and v.mode == "sigma":
        return [0.0] * len(v.params) if isinstance(v.params, list) else 0.0
    return base


def _check_base(spec: SweepSpec, data: dict) -> None:
    for v in spec.vary:
        if v.mode != "sigma":
            continue
        base = _base_value(v, data)
        nums = base if isinstance(base, list) else [base]
        if base is None or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                   for x in nums):
            raise InputError(f"{spec.path.name}: [vary] {v.key}: sigma needs a number (or a "
                             f"list of numbers) in the base scene, found {base!r}")
        if isinstance(v.params, list) and len(v.params) != len(nums):
            raise InputError(f"{spec.path.name}: [vary] {v.key}: {len(v.params)} sigmas for "
                             f"a value of {len(nums)}")


def _case(index: int, spec: SweepSpec, data: dict, values: dict[str, Any]) -> Case:
    d = copy.deepcopy(data)
    for k, v in values.items():
        scenetoml.put(d, k, v)
    header = f"dualweld sweep case of {spec.scene}\n" + "\n".join(
        f"{k} = {scenetoml._scalar(v)}" for k, v in values.items())
    text = scenetoml.dumps(d, header=header)
    return Case(index=index, id=scenetoml.digest(text), values=values, text=text)


def resolve(spec: SweepSpec) -> list[Case]:
    """Every case of a grid or Monte Carlo sweep, in order; the first is checked as a scene
    (InputError naming the key when the varied scene is refused before any work)."""
    _, data = base_data(spec)
    _check_base(spec, data)
    if spec.kind == "grid":
        combos = itertools.product(*(v.params for v in spec.vary))
        out = [_case(i, spec, data, {v.key: x for v, x in zip(spec.vary, c)})
               for i, c in enumerate(combos)]
    elif spec.kind == "monte_carlo":
        rng = np.random.default_rng(spec.seed)
        out = []
        for i in range(spec.cases):
            vals = {v.key: _draw(v, _base_value(v, data), rng) for v in spec.vary}
            out.append(_case(i, spec, data, vals))
    else:
        raise ValueError(spec.kind)
    if out:
        check_scene_text(out[0].text, f"{spec.path.name}: case 0")
    return out


def check_scene_text(text: str, what: str) -> None:
    """Read (not resolve) a case's scene: InputError prefixed with ``what`` if refused."""
    import tempfile

    from .. import scene

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "scene.toml"
        p.write_text(text, encoding="utf-8")
        try:
            scene.read(p)
        except InputError as exc:
            raise InputError(f"{what}: the varied scene is refused: {exc}") from None
