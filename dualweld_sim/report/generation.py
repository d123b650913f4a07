"""The output folder's layout: complete generations inside ``DIR/.dualweld``, switched by one rename.

::

    DIR/
      report.json -> .dualweld/current/report.json   one link per top-level output name, made by
      plots       -> .dualweld/current/plots          the tool; a link is the tool's only if its
      ...                                             text is exactly ".dualweld/current/<its name>"
      notes.txt                                       anything else is the user's: never touched
      .dualweld/                                      the tool's own folder (a real folder, ours)
        lock                                          flock(2): held while a generation is made,
                                                      switched to or removed (see outlock)
        current -> gen-<32 hex>                       the committed generation
        gen-<32 hex>/                                 a complete output set (+ MANIFEST_NAME)
        current.new-<32 hex>                          only between its creation and the switch

What a reader sees, ``view(DIR)``: every top-level link of the tool resolved through ``current``
(a link whose name the current generation lacks dangles: that name is absent). Every step below
keeps ``view(DIR)`` equal to the previous generation or to the new one:

1. the new generation is written and fsynced (files, then folders) while not current: unseen;
2. a link is added for each of its top-level names that has none: it resolves through the old
   ``current``, and the old generation lacks that name, so it dangles (unseen);
3. ``rename(current.new-<id>, current)``: atomic; before it the old set, after it the new;
4. the links for names the new generation lacks dangle (unseen) and are unlinked; the old
   generation, no longer current, is removed.

A SIGKILL between any two system calls therefore leaves the old or the new set; the leftovers
(a not-current generation, a ``current.new-*`` link, dangling links of the tool) are removed by
the next commit into DIR, under the lock. Deletions are only ever: ``unlink`` of a link of the
tool (which never touches what it points to), ``unlink`` of a ``current.new-*`` link, and the
fd-relative, symlink-safe removal of a ``gen-*`` real folder owned by this user inside
``.dualweld``. No name comes from a file's contents, so no record can be edited to point the
tool at another file. Every call here takes folder descriptors, opened without following links
inside DIR.
"""
from __future__ import annotations

import errno
import json
import os
import re
import shutil
import stat
import uuid
from pathlib import Path

from ..errors import InputError

#: the tool's own folder inside DIR
TOOL_DIR = ".dualweld"
#: inside TOOL_DIR: the link to the committed generation
CURRENT = "current"
#: inside each generation: the list of its files (for people; never read to decide a deletion)
MANIFEST_NAME = ".dualweld-manifest.json"
GEN_RE = re.compile(r"gen-[0-9a-f]{32}")
NEW_LINK_RE = re.compile(r"current\.new-[0-9a-f]{32}")
_NOFOLLOW_DIR = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC


def link_text(name: str) -> str:
    """The text of the tool's link ``DIR/<name>``."""
    return f"{TOOL_DIR}/{CURRENT}/{name}"


def new_gen_name() -> str:
    return f"gen-{uuid.uuid4().hex}"


def reserved(name: str) -> bool:
    """Top-level names a run may not write: the tool's own (``.dualweld*``)."""
    return name.startswith(TOOL_DIR)


def _lstat(name: str, dir_fd: int) -> os.stat_result | None:
    try:
        return os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
    except FileNotFoundError:
        return None


def open_tool_dir(dir_fd: int, shown: Path, create: bool) -> int | None:
    """Open ``DIR/.dualweld`` (made if ``create``) without following a link; it must be a real
    folder owned by this user. None if absent and not ``create``. InputError otherwise."""
    st = _lstat(TOOL_DIR, dir_fd)
    if st is None:
        if not create:
            return None
        try:
            os.mkdir(TOOL_DIR, 0o777, dir_fd=dir_fd)
        except FileExistsError:
            pass
        st = _lstat(TOOL_DIR, dir_fd)
    if st is None or not stat.S_ISDIR(st.st_mode) or st.st_uid != os.geteuid():
        raise InputError(f"--out {shown}: {shown / TOOL_DIR} is not this tool's folder (a link, "
                         "a file, or another user's); move it away or pick another --out")
    fd = os.open(TOOL_DIR, _NOFOLLOW_DIR, dir_fd=dir_fd)
    fst = os.fstat(fd)
    if (fst.st_dev, fst.st_ino) != (st.st_dev, st.st_ino):  # swapped between the two calls
        os.close(fd)
        raise InputError(f"--out {shown}: {shown / TOOL_DIR} changed while opening it")
    return fd


def read_current(tool_fd: int, shown: Path) -> str | None:
    """The committed generation's name, or None before the first commit."""
    try:
        text = os.readlink(CURRENT, dir_fd=tool_fd)
    except FileNotFoundError:
        return None
    except OSError as exc:
        if exc.errno != errno.EINVAL:
            raise
        text = ""
    if not GEN_RE.fullmatch(text):
        raise InputError(f"--out {shown}: {shown / TOOL_DIR / CURRENT} is not a link this tool "
                         "made; move the .dualweld folder away or pick another --out")
    return text


def link_state(dir_fd: int, name: str) -> str:
    """``DIR/<name>``: "absent", "ours" (the tool's link) or "other" (anything else)."""
    st = _lstat(name, dir_fd)
    if st is None:
        return "absent"
    if stat.S_ISLNK(st.st_mode) and os.readlink(name, dir_fd=dir_fd) == link_text(name):
        return "ours"
    return "other"


def seal(tool_fd: int, gen: str) -> list[str]:
    """fsync every file and folder of generation ``gen`` (children before parents) and return
    its files (relative POSIX paths). A link or special file in it is an internal error."""
    files: list[str] = []

    def walk(parent_fd: int, name: str, rel: str) -> None:
        fd = os.open(name, _NOFOLLOW_DIR, dir_fd=parent_fd)
        try:
            for entry in sorted(os.scandir(fd), key=lambda e: e.name):
                sub = f"{rel}{entry.name}"
                if entry.is_dir(follow_symlinks=False):
                    walk(fd, entry.name, sub + "/")
                elif entry.is_file(follow_symlinks=False):
                    ffd = os.open(entry.name, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC,
                                  dir_fd=fd)
                    try:
                        os.fsync(ffd)
                    finally:
                        os.close(ffd)
                    files.append(sub)
                else:
                    raise RuntimeError(f"staged output {sub} is not a plain file or folder")
            os.fsync(fd)
        finally:
            os.close(fd)

    walk(tool_fd, gen, "")
    return files


def write_manifest(tool_fd: int, gen: str, files: list[str]) -> None:
    """The generation's list of files, for people (``DIR/.dualweld/current/`` + MANIFEST_NAME)."""
    gfd = os.open(gen, _NOFOLLOW_DIR, dir_fd=tool_fd)
    try:
        fd = os.open(MANIFEST_NAME, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW
                     | os.O_CLOEXEC, 0o666, dir_fd=gfd)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(json.dumps({"generation": gen, "files": files}, indent=1) + "\n")
            f.flush()
            os.fsync(f.fileno())
        os.fsync(gfd)
    finally:
        os.close(gfd)


def switch(tool_fd: int, gen: str | None) -> None:
    """Make ``gen`` current in one rename (None: no generation, before the first commit)."""
    if gen is None:
        try:
            os.unlink(CURRENT, dir_fd=tool_fd)
        except FileNotFoundError:
            pass
    else:
        tmp = f"{CURRENT}.new-{uuid.uuid4().hex}"
        os.symlink(gen, tmp, dir_fd=tool_fd)
        try:
            os.fsync(tool_fd)
            os.rename(tmp, CURRENT, src_dir_fd=tool_fd, dst_dir_fd=tool_fd)
        except BaseException:
            try:
                os.unlink(tmp, dir_fd=tool_fd)
            except OSError:
                pass
            raise
    os.fsync(tool_fd)


def remove_generation(tool_fd: int, gen: str) -> None:
    """Remove generation folder ``gen`` (a real folder of ours named gen-<hex>, never through a
    link: shutil.rmtree with dir_fd uses fd-relative calls that do not follow links)."""
    if not GEN_RE.fullmatch(gen):
        raise ValueError(gen)
    st = _lstat(gen, tool_fd)
    if st is None or not stat.S_ISDIR(st.st_mode) or st.st_uid != os.geteuid():
        return
    shutil.rmtree(gen, dir_fd=tool_fd)


def remove_leftovers(tool_fd: int, keep: set[str]) -> list[str]:
    """Remove what killed runs left in ``.dualweld`` (call only under the lock): generations
    other than ``keep`` and ``current.new-*`` links. Returns the names removed."""
    removed = []
    for entry in os.scandir(tool_fd):
        name = entry.name
        if GEN_RE.fullmatch(name) and name not in keep:
            remove_generation(tool_fd, name)
            removed.append(name)
        elif NEW_LINK_RE.fullmatch(name) and entry.is_symlink():
            os.unlink(name, dir_fd=tool_fd)
            removed.append(name)
    return removed


def add_links(dir_fd: int, names: list[str], shown: Path) -> list[str]:
    """Make the tool's link ``DIR/<name>`` for each name that has none; returns those made.
    A name taken by anything else raises InputError (after unlinking the links made here)."""
    made: list[str] = []
    try:
        for name in names:
            state = link_state(dir_fd, name)
            if state == "ours":
                continue
            if state == "other":
                raise InputError(in_the_way(shown, name))
            os.symlink(link_text(name), name, dir_fd=dir_fd)
            made.append(name)
    except BaseException:
        remove_links(dir_fd, made)
        raise
    return made


def remove_links(dir_fd: int, names: list[str]) -> None:
    """Unlink those of ``DIR/<name>`` that are the tool's links (unlink never follows a link)."""
    for name in names:
        if link_state(dir_fd, name) == "ours":
            os.unlink(name, dir_fd=dir_fd)


def stale_links(dir_fd: int, keep: set[str]) -> list[str]:
    """The tool's links in DIR whose names are not in ``keep``."""
    return sorted(e.name for e in os.scandir(dir_fd)
                  if e.name not in keep and e.is_symlink() and link_state(dir_fd, e.name) == "ours")


def in_the_way(shown: Path, name: str) -> str:
    return (f"--out {shown}: {shown / name} is in the way: not a link this tool made (your "
            "file, or an older dualweld's output); move it away or pick another --out")
