"""A scene as TOML data: dotted keys, file paths made to resolve from anywhere, a writer and the
hash that names a resolved case.

Only plain data is handled (tables of strings, numbers, booleans and arrays of them): what scene
files hold. Floats are written with ``repr`` so that a written scene reads back to the same bits.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
from pathlib import Path
from typing import Any

from ..errors import InputError


def read(path: Path) -> dict[str, Any]:
    """The TOML data of a scene file (InputError naming the file when it does not parse)."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the scene ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None


def split_key(key: str) -> tuple[str, str]:
    """``"weld.spot_mm"`` -> ("weld", "spot_mm")."""
    table, dot, name = key.partition(".")
    if not dot or not table or not name or "." in name:
        raise ValueError(key)
    return table, name


def get(data: dict, key: str, default: Any = None) -> Any:
    table, name = split_key(key)
    t = data.get(table)
    return t.get(name, default) if isinstance(t, dict) else default


def put(data: dict, key: str, value: Any) -> None:
    table, name = split_key(key)
    data.setdefault(table, {})[name] = value


def drop(data: dict, key: str) -> None:
    table, name = split_key(key)
    if isinstance(data.get(table), dict):
        data[table].pop(name, None)


def absolute_paths(data: dict, base_dir: Path) -> dict:
    """A copy of ``data`` whose strings naming a file relative to ``base_dir`` resolve from any
    folder: a bundled scene's data file keeps its relative name (the reader finds bundled data
    from anywhere, also on a cluster's workers that have the package); any other file becomes
    its absolute path (a cluster's workers then need the same file system)."""
    from ..resources import bundled_data_file

    def fix(v: Any) -> Any:
        if isinstance(v, list):
            return [fix(x) for x in v]
        if not isinstance(v, str) or not v or "\x00" in v or "\n" in v:
            return v
        try:
            f = base_dir / v
            if not f.is_file():
                return v
        except (OSError, ValueError):
            return v
        b = bundled_data_file(v)
        if b is not None and b.resolve() == f.resolve():
            return v
        return str(f.resolve())

    out = copy.deepcopy(data)
    for table in out.values():
        if isinstance(table, dict):
            for k, v in table.items():
                table[k] = fix(v)
    return out


# ----------------------------------------------------------------------------- writer
def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    if hasattr(v, "item"):       # a numpy scalar
        return _scalar(v.item())
    raise TypeError(f"cannot write {type(v).__name__} into a scene")


def _string(v: str) -> str:
    """A TOML basic string (JSON's escapes, and DEL, which TOML wants escaped too)."""
    return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")


_BARE = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


def _bare(key: str) -> str:
    return key if key and set(key) <= _BARE else _string(key)


def dumps(data: dict, header: str = "") -> str:
    """TOML text of ``data`` (top-level scalars first, then one ``[table]`` per table)."""
    lines = [f"# {ln}" if ln else "#" for ln in header.splitlines()]
    scalars = {k: v for k, v in data.items() if not isinstance(v, dict)}
    for k, v in scalars.items():
        lines.append(f"{_bare(k)} = {_scalar(v)}")
    for name, table in data.items():
        if isinstance(table, dict):
            _table(lines, [name], table)
    return "\n".join(lines) + "\n"


def _table(lines: list[str], path: list[str], table: dict) -> None:
    if lines:
        lines.append("")
    lines.append("[" + ".".join(_bare(p) for p in path) + "]")
    for k, v in table.items():
        if not isinstance(v, dict):
            lines.append(f"{_bare(k)} = {_scalar(v)}")
    for k, v in table.items():
        if isinstance(v, dict):
            _table(lines, path + [k], v)


def digest(text: str) -> str:
    """The case id: the first 12 hex digits of the SHA-256 of the resolved scene's text."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]
