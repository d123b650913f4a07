"""The sweep file (TOML): what scene, which kind of sweep, what varies.

    [sweep]
    scene = "zhang2012_seam2"     # a bundled scene's name, or a file relative to the sweep file
    kind = "monte_carlo"          # "grid", "monte_carlo" or "search"
    cases = 64                    # monte_carlo: draws; search: candidates (the budget)
    seed = 1
    timeout_s = 600               # per case (a case past it becomes a row with its error)
    plots = false                 # the runs' plots (video is always off)
    [set]                         # fixed overrides of every case, dotted scene keys
    "seam.mitre" = 3
    [vary]
    "weld.spot_mm" = { sigma = [2.0, 2.0, 2.0] }        # normal around the scene's value
    "weld.torch_roll_deg" = { uniform = [230.0, 250.0] }
    "weld.speed_mm_s" = { values = [8.0, 16.0] }        # grid axes (monte_carlo: drawn from)
    [search]                      # kind = "search": see sweep.search.SearchOptions

Values are in the scene's own units (the key says which: ``_mm``, ``_deg``). Errors are
InputError naming the sweep file, the line and the key.
"""
from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError

KINDS = ("grid", "monte_carlo", "search")
_SWEEP_KEYS = {"scene", "kind", "cases", "seed", "timeout_s", "plots", "description"}
_TABLES = {"sweep", "set", "vary", "search"}
#: cases a sweep may have (a grid's product too); more is refused, naming the key
MAX_CASES = 100_000


@dataclass(frozen=True)
class Vary:
    """How one dotted scene key varies: ``mode`` "sigma" (normal about the base value, these
    standard deviations), "uniform" ((lo, hi)) or "values" (a list of values)."""

    key: str
    mode: str
    params: Any


@dataclass(frozen=True)
class SweepSpec:
    path: Path
    scene: str
    kind: str
    cases: int
    seed: int
    timeout_s: float
    plots: bool
    fixed: dict[str, Any] = field(default_factory=dict)
    vary: tuple[Vary, ...] = ()
    search: dict[str, Any] = field(default_factory=dict)
    description: str = ""


def _line(text: str, key: str) -> int | None:
    pat = re.compile(r'^\s*(?:"%s"|%s)\s*=' % (re.escape(key), re.escape(key)))
    for i, ln in enumerate(text.splitlines(), 1):
        if pat.match(ln):
            return i
    return None


class _Reader:
    def __init__(self, path: Path, text: str):
        self.path, self.text = path, text

    def fail(self, table: str, key: str, msg: str) -> InputError:
        line = _line(self.text, key)
        at = f"{self.path.name}:{line}" if line else self.path.name
        return InputError(f"{at}: [{table}] {key}: {msg}")


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _numbers(x: Any) -> bool:
    return _number(x) or (isinstance(x, list) and len(x) > 0 and all(_number(v) for v in x))


def read(path: str | Path) -> SweepSpec:
    """Read and check a sweep file (InputError, exit 2, naming file, line and key)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read the sweep file ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{p.name}: not valid TOML ({exc})") from None
    r = _Reader(p, text)
    for t in data:
        if t not in _TABLES:
            raise r.fail(t, t, f"unknown table; a sweep file has [{'], ['.join(sorted(_TABLES))}]")
        if not isinstance(data[t], dict):
            raise r.fail(t, t, "must be a table")
    sw = data.get("sweep")
    if sw is None:
        raise InputError(f"{p.name}: missing [sweep] table (scene, kind, cases, seed)")
    for k in sw:
        if k not in _SWEEP_KEYS:
            raise r.fail("sweep", k, f"unknown key; [sweep] takes {', '.join(sorted(_SWEEP_KEYS))}")
    scene = sw.get("scene")
    if not isinstance(scene, str) or not scene:
        raise r.fail("sweep", "scene", "give the base scene: a bundled name or a file")
    kind = sw.get("kind", "monte_carlo")
    if kind not in KINDS:
        raise r.fail("sweep", "kind", f"{kind!r} is not one of {', '.join(KINDS)}")
    cases = sw.get("cases", 0 if kind == "grid" else None)
    if kind != "grid" and (not isinstance(cases, int) or isinstance(cases, bool) or cases < 1
                           or cases > MAX_CASES):
        raise r.fail("sweep", "cases", f"a whole number 1..{MAX_CASES} (got {cases!r})")
    seed = sw.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise r.fail("sweep", "seed", f"a whole number >= 0 (got {seed!r})")
    timeout = sw.get("timeout_s", 600.0)
    if not _number(timeout) or timeout <= 0:
        raise r.fail("sweep", "timeout_s", f"a time > 0 s (got {timeout!r})")
    plots = sw.get("plots", False)
    if not isinstance(plots, bool):
        raise r.fail("sweep", "plots", "true or false")
    fixed = dict(data.get("set", {}))
    for k in fixed:
        _check_key(r, "set", k)
    vary = []
    for k, v in data.get("vary", {}).items():
        _check_key(r, "vary", k)
        if k in fixed:
            raise r.fail("vary", k, "both set and varied")
        vary.append(_vary(r, kind, k, v))
    if kind == "grid" and not vary:
        raise InputError(f"{p.name}: a grid needs [vary] keys with values = [...]")
    if kind == "grid":
        n = math.prod(len(v.params) for v in vary)
        if n > MAX_CASES:
            raise r.fail("vary", vary[0].key, f"the grid has {n} cases, more than {MAX_CASES}")
    if kind == "search" and vary:
        raise r.fail("vary", vary[0].key, "a search varies the placement itself (spot, travel "
                     "yaw, torch roll, grip): set its ranges in [search]")
    return SweepSpec(path=p, scene=scene, kind=kind, cases=int(cases or 0), seed=seed,
                     timeout_s=float(timeout), plots=plots, fixed=fixed, vary=tuple(vary),
                     search=dict(data.get("search", {})), description=str(sw.get("description", "")))


def _check_key(r: _Reader, table: str, key: str) -> None:
    parts = key.split(".")
    if len(parts) != 2 or not all(parts):
        raise r.fail(table, key, 'name a scene key as "table.key" (e.g. "weld.spot_mm")')


def _vary(r: _Reader, kind: str, key: str, v: Any) -> Vary:
    if not isinstance(v, dict) or len(v) != 1 or next(iter(v)) not in ("sigma", "uniform",
                                                                        "values"):
        raise r.fail("vary", key, "give one of { sigma = ... }, { uniform = [lo, hi] }, "
                     "{ values = [...] }")
    mode, prm = next(iter(v.items()))
    if kind == "grid" and mode != "values":
        raise r.fail("vary", key, "a grid combines values = [...] lists (sigma and uniform are "
                     "for monte_carlo)")
    if mode == "sigma":
        if not _numbers(prm) or any(x < 0 for x in (prm if isinstance(prm, list) else [prm])):
            raise r.fail("vary", key, "sigma is a standard deviation >= 0, or a list of them")
    elif mode == "uniform":
        ok = isinstance(prm, list) and len(prm) == 2 and all(_numbers(x) for x in prm) and \
            type(prm[0]) is type(prm[1]) and (not isinstance(prm[0], list)
                                              or len(prm[0]) == len(prm[1]))
        if not ok:
            raise r.fail("vary", key, "uniform = [lo, hi] (lists of equal length for a vector)")
        lo, hi = (x if isinstance(x, list) else [x] for x in prm)
        if any(a > b for a, b in zip(lo, hi)):
            raise r.fail("vary", key, f"uniform lo > hi ({prm})")
    else:
        if not isinstance(prm, list) or not prm:
            raise r.fail("vary", key, "values = [v1, v2, ...], at least one")
    return Vary(key, mode, prm)
