"""Checks of ``--out`` and ``--junit`` before any work: refuse (InputError, exit 2) what a run could
not commit, and create nothing while checking.

Refused: a DIR that is not a folder (or a dangling link), one inside a ``.dualweld`` folder (the
tool's own files), a DIR whose ``.dualweld`` or ``current`` is not the tool's, a top-level output
name in DIR taken by anything but the tool's link (a user's file or folder, a link elsewhere, an
older dualweld's plain file), a ``--junit`` that is an output or one of the tool's files, lies in
a subfolder of DIR, is a folder or not a regular file, and a DIR another run holds the lock of.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path

from ..errors import InputError
from . import generation as gen
from . import outlock

#: the top-level names a run may write into DIR (the pipelines' outputs; a name missing here
#: is still checked at commit, after the work)
OUTPUT_NAMES = ("report.json", "report.md", "trajectory.csv", "sim.csv", "seam.csv",
                "model.xml", "plots", "pass.mp4", "junit.xml")


def real_dir(out: Path) -> Path:
    """The folder DIR names (its own link followed: DIR is the user's choice), made absolute
    even when it does not exist yet."""
    return Path(os.path.realpath(out))


def _existing_ancestor(p: Path) -> Path | None:
    return next((a for a in [p, *p.absolute().parents] if a.exists()), None)


def check_output_paths(out: Path, junit: Path | None) -> None:
    """Raise InputError for an --out / --junit a run could not commit; touch nothing."""
    out, shown = Path(out), Path(out)
    if out.is_symlink() and not out.exists():
        raise InputError(f"--out {shown}: a link to {os.readlink(out)}, which does not exist")
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {shown}: exists and is not a folder")
    real = real_dir(out)
    if gen.TOOL_DIR in real.parts:
        raise InputError(f"--out {shown}: is inside a {gen.TOOL_DIR} folder (the tool's own "
                         "files of another output folder)")
    parent = _existing_ancestor(real)
    if parent is None or not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"--out {shown}: cannot create or write into it ({parent} is not "
                         "writable)")
    if junit is not None:
        _check_junit(Path(junit), real, shown)
    if out.exists():
        _check_dir(real, shown, junit)


def _check_dir(real: Path, shown: Path, junit: Path | None) -> None:
    dfd = os.open(real, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    try:
        tfd = gen.open_tool_dir(dfd, shown, create=False)
        names = set(OUTPUT_NAMES)
        if junit is not None and Path(os.path.realpath(Path(junit).parent)) == real:
            names.add(Path(junit).name)
        for name in sorted(names):
            if gen.link_state(dfd, name) == "other":
                raise InputError(gen.in_the_way(shown, name))
        if tfd is not None:
            try:
                gen.read_current(tfd, shown)
                if outlock.is_held(tfd):
                    raise InputError(outlock.busy_message(shown))
            finally:
                os.close(tfd)
    finally:
        os.close(dfd)


def _check_junit(junit: Path, real_out: Path, shown_out: Path) -> None:
    parent = Path(os.path.realpath(junit.parent))
    where = f"--junit {junit}"
    if junit.name in ("", ".", "..") or gen.reserved(junit.name) or gen.TOOL_DIR in parent.parts:
        raise InputError(f"{where}: is one of the tool's own files (under {gen.TOOL_DIR})")
    if parent == real_out:
        if junit.name in OUTPUT_NAMES and junit.name != "junit.xml":
            raise InputError(f"{where}: is one of the run's outputs in --out {shown_out}")
    elif real_out in parent.parents:
        raise InputError(f"{where}: is in a subfolder of --out {shown_out}; put it in "
                         f"{shown_out} itself or outside it")
    try:
        st = os.stat(junit, follow_symlinks=False)
    except FileNotFoundError:
        st = None
    if st is not None and stat.S_ISLNK(st.st_mode):
        try:
            st = os.stat(junit)
        except FileNotFoundError:
            st = None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise InputError(f"{where}: is a folder, expected a file name")
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise InputError(f"{where}: exists and is not a regular file")
    anc = _existing_ancestor(parent)
    if anc is None or not anc.is_dir() or not os.access(anc, os.W_OK | os.X_OK):
        raise InputError(f"{where}: cannot write there")
