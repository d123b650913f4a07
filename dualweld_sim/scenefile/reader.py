"""Reading scene files (TOML): the text, the parse, and typed access to its tables.

Scene content is data: nothing in it is evaluated. Every refusal is an InputError naming the
file, the line of the key, the table and what is wrong (with the nearest valid key or name for
a misspelt one). Degrees and millimetres appear only in key names ending ``_deg`` and ``_mm``;
the readers of the tables convert them to SI.
"""
from __future__ import annotations

import difflib
import json
import math
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from .. import transforms as tf
from ..errors import InputError

#: bounds of what a scene may give; anything outside is refused as a units or typing slip
MAX_POSITION_MM = 100_000.0              # positions in a cell: within 100 m
MAX_TOOL_MM = 10_000.0                   # tool and grip offsets: within 10 m
MAX_ANGLE_DEG = 360.0                    # roll-pitch-yaw, yaw and roll angles
MIN_SIZE_MM, MAX_SIZE_MM = 1.0, 10_000.0  # workpiece dimensions
MAX_SCENE_BYTES = 1_000_000              # a scene file is a few kB
MAX_NAME_CHARS = 200
#: the ranges above as (lo, hi) pairs for the readers
POS_MM = (-MAX_POSITION_MM, MAX_POSITION_MM)
TOOL_MM = (-MAX_TOOL_MM, MAX_TOOL_MM)
ANGLE_DEG = (-MAX_ANGLE_DEG, MAX_ANGLE_DEG)
SIZE_MM = (MIN_SIZE_MM, MAX_SIZE_MM)

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_HEADER = re.compile(r"^\[\[?\s*([^\[\]]*?)\s*\]\]?\s*(#.*)?$")


def _toml(v: Any, depth: int = 0) -> str:
    """A value as TOML would spell it (true, "text", [1, 2], {a = 1}), nested at most 8 deep."""
    if depth > 8:
        return "..."
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x, depth + 1) for x in v[:8]) + (", ...]" if len(v) > 8
                                                                       else "]")
    if isinstance(v, dict):
        items = [f"{k if _BARE_KEY.fullmatch(k) else json.dumps(k)} = {_toml(x, depth + 1)}"
                 for k, x in list(v.items())[:8]]
        return "{" + ", ".join(items) + (", ...}" if len(v) > 8 else "}")
    if hasattr(v, "isoformat"):
        return v.isoformat()
    return repr(v)


def show(v: Any, limit: int = 60) -> str:
    """A value as TOML spells it, cut to ``limit`` characters (messages stay one short line)."""
    s = _toml(v)
    return s if len(s) <= limit else s[:limit - 3] + "..."


def _as_float(v: Any) -> float | None:
    """v as a finite float if it is a TOML number (not a bool), else None."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    try:
        f = float(v)
    except OverflowError:   # TOML integers are unbounded in tomllib
        return None
    return f if math.isfinite(f) else None


#: the list of a table's valid keys in an unknown-key message is cut after this many characters
#: (the message stays one short line; the tables' keys are documented in docs/)
KEY_LIST_CHARS = 280


def _key_list(valid: set[str]) -> str:
    """The valid keys, sorted, comma-separated; a long list cut after KEY_LIST_CHARS with the
    number left out."""
    names = sorted(valid)
    text = ", ".join(names)
    if len(text) <= KEY_LIST_CHARS:
        return text
    shown: list[str] = []
    for n in names:
        if len(", ".join(shown + [n])) > KEY_LIST_CHARS - 20:
            break
        shown.append(n)
    return ", ".join(shown) + f", ... ({len(names) - len(shown)} more)"


def _range_text(lo: float | None, hi: float | None) -> str:
    if lo is not None and hi is not None:
        return f"outside [{lo:g}, {hi:g}]"
    return f"below {lo:g}" if lo is not None else f"above {hi:g}"


class SceneReader:
    """Typed access to a parsed scene; every refusal is an InputError naming file, line, key.

    ``text`` (the file's text) lets messages carry the line of the key; without it they name
    the file and the table only.
    """

    def __init__(self, path: Path, data: dict[str, Any], text: str | None = None,
                 schema: dict[str, set[str]] | None = None):
        self.path = path
        self.data = data
        self.text = text
        #: the valid keys of each table ("" = the top level), set once the cell is known
        self.schema: dict[str, set[str]] = dict(schema or {})
        #: files named by the scene and not found: (table, key, value as written)
        self.missing: list[tuple[str, str, str]] = []

    # -- locating keys in the text (best effort: plain and quoted keys, [table] headers)
    def line_of(self, table: str, key: str | None = None) -> int | None:
        """Line of ``key`` in ``[table]`` (of the table header if key is None or not found)."""
        if self.text is None:
            return None
        current, header_line = "", None
        key_re = None if key is None else re.compile(
            r"""^\s*(?:"{0}"|'{0}'|{0})\s*[=.]""".format(re.escape(key)))
        for i, raw in enumerate(self.text.splitlines(), start=1):
            m = _HEADER.match(raw.strip())
            if m:
                current = m.group(1).strip().strip("\"'")
                if table == "" and key is not None and current == key:
                    return i
                if current == table and header_line is None:
                    header_line = i
                continue
            if key_re is not None and current == table and key_re.match(raw):
                return i
        return header_line

    def fail(self, where: str, msg: str, key: str | None = None) -> InputError:
        table = "" if where == "top level" else where
        line = self.line_of(table, key) if (key is not None or table) else None
        at = f"{self.path.name}:{line}" if line else self.path.name
        return InputError(f"{at}: [{where}] {msg}")

    def check_keys(self, table: str, d: dict[str, Any], valid: set[str] | None = None) -> None:
        valid = self.schema.get(table, set()) if valid is None else valid
        for key in d:
            if key not in valid:
                near = difflib.get_close_matches(key, sorted(valid), n=1)
                hint = f"; did you mean {show(near[0])}?" if near else ""
                home = [t for t, keys in self.schema.items() if t and t != table and key in keys]
                if home and not near:  # a key of another table, e.g. a scene of an older version
                    hint = f"; it belongs in [{home[0]}]"
                where = table or "top level"
                raise self.fail(where, f"unknown key {show(key)}{hint} "
                                f"(valid: {_key_list(valid)})", key)

    def table(self, name: str, required: bool = True, valid: set[str] | None = None
              ) -> dict[str, Any]:
        if name not in self.data:
            if required:
                raise self.fail("top level", f"missing table [{name}]", name)
            return {}
        d = self.data[name]
        if not isinstance(d, dict):
            raise self.fail(name, f"must be a table, got {show(d)}", None)
        self.check_keys(name, d, valid)
        return d

    def number(self, table: str, d: dict[str, Any], key: str, default: float | None = None,
               lo: float | None = None, hi: float | None = None, positive: bool = False) -> float:
        if key not in d:
            if default is None:
                raise self.fail(table, f"missing key {show(key)}")
            return float(default)
        v = d[key]
        f = _as_float(v)
        if f is None:
            raise self.fail(table, f"{key} must be a finite number, got {show(v)}", key)
        if positive and f <= 0:
            raise self.fail(table, f"{key} must be > 0, got {show(v)}", key)
        if (lo is not None and f < lo) or (hi is not None and f > hi):
            raise self.fail(table, f"{key} = {show(v)} is {_range_text(lo, hi)}", key)
        return f

    def integer(self, table: str, d: dict[str, Any], key: str, default: int | None = None,
                lo: int | None = None, hi: int | None = None) -> int:
        if key not in d:
            if default is None:
                raise self.fail(table, f"missing key {show(key)}")
            return int(default)
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(table, f"{key} must be an integer, got {show(v)}", key)
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise self.fail(table, f"{key} = {show(v)} is {_range_text(lo, hi)}", key)
        return v

    def vector(self, table: str, d: dict[str, Any], key: str, n: int,
               default: list[float] | None = None, lo: float | None = None,
               hi: float | None = None) -> np.ndarray:
        if key not in d:
            if default is None:
                raise self.fail(table, f"missing key {show(key)}")
            return np.asarray(default, dtype=float)
        v = d[key]
        vals = [_as_float(x) for x in v] if isinstance(v, list) else []
        if not isinstance(v, list) or len(v) != n or any(x is None for x in vals):
            raise self.fail(table, f"{key} must be a list of {n} finite numbers, got {show(v)}",
                            key)
        for i, x in enumerate(vals):
            if (lo is not None and x < lo) or (hi is not None and x > hi):
                raise self.fail(table, f"{key}[{i}] = {show(v[i])} is {_range_text(lo, hi)}",
                                key)
        return np.asarray(vals, dtype=float)

    def string(self, table: str, d: dict[str, Any], key: str, default: str | None = None) -> str:
        if key not in d:
            if default is None:
                raise self.fail(table, f"missing key {show(key)}")
            return default
        v = d[key]
        if not isinstance(v, str):
            raise self.fail(table, f"{key} must be a string, got {show(v)}", key)
        return v

    def boolean(self, table: str, d: dict[str, Any], key: str, default: bool) -> bool:
        v = d.get(key, default)
        if not isinstance(v, bool):
            raise self.fail(table, f"{key} must be true or false, got {show(v)}", key)
        return v

    def choice(self, table: str, d: dict[str, Any], key: str, default: str | None,
               choices: list[str] | tuple[str, ...], what: str) -> str:
        """A string that must be one of ``choices`` (the message lists them, nearest first)."""
        v = self.string(table, d, key, default)
        if v not in choices:
            near = difflib.get_close_matches(v, list(choices), n=1)
            hint = f"; did you mean {show(near[0])}?" if near else ""
            raise self.fail(table, f"unknown {what} {show(v)}{hint} (available: "
                            f"{', '.join(choices)})", key)
        return v

    def text_line(self, table: str, d: dict[str, Any], key: str, default: str) -> str:
        """A short one-line string (names): no control characters, at most MAX_NAME_CHARS."""
        v = self.string(table, d, key, default)
        if not v.strip() or len(v) > MAX_NAME_CHARS or any(ord(c) < 32 or ord(c) == 127
                                                            for c in v):
            raise self.fail(table, f"{key} must be a non-empty line of at most {MAX_NAME_CHARS} "
                            f"characters without control characters, got {show(v)}", key)
        return v

    def file(self, table: str, d: dict[str, Any], key: str) -> Path:
        """A file named relative to the scene file's folder; for a scene copied out of the
        bundled ones, the bundled file of that relative name. A file found in neither is
        recorded in ``missing`` (see :meth:`raise_missing`) and its would-be path returned."""
        v = self.string(table, d, key)
        if not v or "\x00" in v:
            raise self.fail(table, f"{key} must name a file, got {show(v)}", key)
        f = self.path.parent / v
        try:
            is_dir, ok = f.is_dir(), f.is_file()
        except OSError:
            is_dir = ok = False
        if is_dir:
            raise self.fail(table, f"{key} {show(v)} is a directory, expected a file", key)
        if ok:
            return f.resolve()
        from ..resources import bundled_data_file

        bundled = bundled_data_file(v)
        if bundled is not None:
            return bundled
        self.missing.append((table, key, v))
        return f.absolute()

    def raise_missing(self) -> None:
        """Refuse the scene if any file it names was not found: one message listing them all."""
        if not self.missing:
            return
        where = f"(relative to the scene file's folder {self.path.parent.resolve()}, nor among "\
                "the bundled scenes' data)"
        if len(self.missing) == 1:
            table, key, v = self.missing[0]
            raise self.fail(table, f"{key} file {show(v)} not found {where}", key)
        items = "; ".join(f"[{t}] {k} = {show(v)}" for t, k, v in self.missing)
        raise InputError(f"{self.path.name}: {len(self.missing)} files not found {where}: "
                         f"{items}")


def pose_mm_deg(xyz_mm: np.ndarray, rpy_deg: np.ndarray) -> np.ndarray:
    return tf.from_xyz_rpy(xyz_mm * 1e-3, np.deg2rad(rpy_deg))


def read_scene_text(p: Path) -> str:
    """The scene file's text; InputError for a missing, unreadable, oversized or binary file."""
    try:
        if not p.exists():
            raise InputError(f"scene file not found: {p}")
        if p.is_dir():
            raise InputError(f"scene file {p} is a directory, expected a TOML file")
        if not p.is_file():
            raise InputError(f"scene file {p} is not a regular file (a device or pipe?)")
        if p.stat().st_size > MAX_SCENE_BYTES:
            raise InputError(f"scene file {p} is {p.stat().st_size} bytes; a scene is at most "
                             f"{MAX_SCENE_BYTES} bytes")
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{p.name}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
        why = getattr(exc, "strerror", None) or str(exc)
        raise InputError(f"scene file {p}: cannot read ({why})") from None


def parse_toml(p: Path, text: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            n = int(m.group(1))
            lines = text.splitlines()
            src = lines[n - 1].strip() if 0 < n <= len(lines) else ""
            msg = msg[:m.start()].strip()
            raise InputError(f"{p.name}:{n}: broken TOML: {msg} at line {n}, column "
                             f"{m.group(2)}" + (f": {show(src, 80)}" if src else "")) from None
        raise InputError(f"{p.name}: broken TOML: {msg}") from None
    except RecursionError:
        raise InputError(f"{p.name}: broken TOML: arrays or tables nested too deeply") from None
    except ValueError as exc:  # an integer beyond Python's int-from-text limit (4300 digits)
        m = re.search(r"\d{1000,}", text)
        n = text.count("\n", 0, m.start()) + 1 if m else None
        at = f"{p.name}:{n}" if n else p.name
        raise InputError(f"{at}: broken TOML: number too long ({show(str(exc), 70)})") from None


def check_type_keys(r: SceneReader, table: str, d: dict[str, Any], kind: str,
                     by_type: dict[str, set[str]]) -> None:
    """Refuse keys that belong to another type of this table (the message names the types
    that take them); misspelt keys were refused already by the table's schema."""
    valid = by_type[kind]
    for key in d:
        if key not in valid:
            owners = [t for t, keys in by_type.items() if key in keys]
            raise r.fail(table, f"{key} does not apply to type = {show(kind)} (it belongs to "
                         f"type {' or '.join(show(o) for o in owners)}; valid here: "
                         f"{', '.join(sorted(valid))})", key)

