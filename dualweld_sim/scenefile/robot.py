"""A scene's robot, read from a ``[table]``: a registered name, a ``.urdf`` file (relative to
the scene file, with optional base link, tool link and package root) or an OPW parameter table
(``robots.opw.from_table``), as a :class:`~dualweld_sim.robots.source.RobotSource`. Shared by
the cells whose scenes name their robots (InputError naming the file, line and key)."""
from __future__ import annotations

from typing import Any

from ..errors import InputError
from ..robots.source import RobotSource
from .reader import SceneReader, show

#: the per-robot keys of a robot given by its URDF file
LINK_KEYS = ("base_link", "tool_link", "package_path")


def link_options(r: SceneReader, table: str, d: dict[str, Any], keys: dict[str, str]
                 ) -> dict[str, tuple[str, str]]:
    """The URDF options given: ``{option: (key as written, value)}`` for ``keys``
    (option -> the scene key that gives it, e.g. ``{"tool_link": "r1_tool_link"}``)."""
    return {name: (kk, r.text_line(table, d, kk, "")) for name, kk in keys.items() if kk in d}


def opw_source(r: SceneReader, table: str, d: dict[str, Any], key: str, name: str
               ) -> RobotSource:
    """A robot given by the OPW table ``[table] key`` (``key = {...}`` or ``[table.key]``),
    validated (InputError naming the file, the line and the key)."""
    line = r.line_of(f"{table}.{key}") or r.line_of(table, key)
    where = f"{r.path.name}:{line}: [{table}] {key}" if line else f"{r.path.name}: [{table}] {key}"
    return RobotSource.from_opw(d[key], where, name)


def robot_source(r: SceneReader, table: str, d: dict[str, Any], key: str, default: str,
                 registered: list[str], opt: dict[str, tuple[str, str]], *, opw: bool = False,
                 name: str = "robot", cell: str = "this cell") -> RobotSource:
    """The robot ``[table] key`` gives: an OPW table (``opw``: ``key`` is an OPW key; ``name``
    labels it), else a registered name (one of ``registered``, default ``default``) or a
    ``.urdf`` file with the URDF options ``opt`` (see :func:`link_options`). The robot must
    have 6 joints."""
    if opw:
        if opt:
            kk = next(iter(opt.values()))[0]
            raise r.fail(table, f"{kk} applies to a robot given by its URDF file, and "
                         f"{key} gives it by OPW parameters", kk)
        return opw_source(r, table, d, key, name)
    v = r.string(table, d, key, default)
    if not v.lower().endswith(".urdf"):
        if opt:
            kk = next(iter(opt.values()))[0]
            raise r.fail(table, f"{kk} applies to a robot given by its URDF file, and "
                         f"{key} = {show(v)} is a registered robot", kk)
        return RobotSource(name=r.choice(table, d, key, default, registered, "robot model"))
    f = r.path.parent / v
    if not f.is_file():  # a scene copied out of the bundled ones: the bundled robot
        from ..resources import bundled_data_file
        f = bundled_data_file(v) or f
    if not f.is_file():
        raise r.fail(table, f"{key}: URDF file {show(v)} not found (looked for "
                     f"{f.absolute()}; a path relative to the scene file)", key)
    pkg = None
    if "package_path" in opt:
        kk, pv = opt["package_path"]
        pkg = (r.path.parent / pv).resolve()
        if not pkg.is_dir():
            raise r.fail(table, f"{kk} {show(pv)} is not a folder (looked for {pkg})", kk)
    src = RobotSource(urdf=f.resolve(), base_link=opt.get("base_link", (0, None))[1],
                      tool_link=opt.get("tool_link", (0, None))[1], package_path=pkg)
    try:
        robot = src.load()
    except InputError as exc:
        raise r.fail(table, f"{key} = {show(v)}: {exc}", key) from None
    if robot.n != 6:
        raise r.fail(table, f"{key} = {show(v)} has {robot.n} joints; {cell} takes 6-axis "
                     "arms", key)
    return src


__all__ = ["LINK_KEYS", "link_options", "opw_source", "robot_source"]
