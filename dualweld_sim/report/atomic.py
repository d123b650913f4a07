"""Atomic outputs: a run writes into a staging folder and moves the finished set into place.

A run that is killed or fails before ``commit`` leaves the previous run's outputs untouched and
no partial file behind: the staging folder is removed on the way out (SIGINT raises
KeyboardInterrupt, SIGTERM / SIGHUP raise :class:`~dualweld_sim.errors.Terminated` once
:func:`handle_signals` is active, as in the CLI). ``commit`` itself is a critical section: a
signal arriving while it moves files is held until the whole set is in place, so DIR holds
either the previous run's outputs or the new ones, never a mix. Files the previous run wrote
(listed in DIR's ``.dualweld.manifest``) that the new run did not write are removed at commit,
so DIR never pairs a new report with an old trajectory or video.

Only SIGKILL (or a power cut) can leave a staging folder behind; it is hidden
(``.dualweld-<pid>-*``) and removed by the next run into the same DIR once that pid is gone.
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

from ..errors import InputError, Terminated

STAGE_PREFIX = ".dualweld-"
#: the files the last committed run wrote into DIR (relative paths, JSON list)
MANIFEST = ".dualweld.manifest"
#: the signals a run turns into exceptions (and holds during a commit)
HANDLED_SIGNALS = tuple(s for s in (getattr(signal, "SIGINT", None),
                                    getattr(signal, "SIGTERM", None),
                                    getattr(signal, "SIGHUP", None)) if s is not None)

_critical_depth = 0
_pending: list[int] = []


def _read_umask() -> int:
    mask = os.umask(0o022)  # the only way to read it; at import, before any thread runs
    os.umask(mask)
    return mask


#: the process's umask, read once
_UMASK = _read_umask()


def replace_new_file(tmp: str | Path, dst: str | Path) -> None:
    """``os.replace(tmp, dst)`` with the permissions a plainly created file gets (0666 less the
    umask): ``tempfile.mkstemp`` creates 0600 files, and an MP4 or a plot moved into place as
    such could not be read by a CI artifact collector or a colleague."""
    os.chmod(tmp, 0o666 & ~_UMASK)
    os.replace(tmp, dst)


def _raise_for(signum: int) -> None:
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(signum)


def _on_signal(signum: int, frame) -> None:  # noqa: ARG001 - signal handler signature
    if _critical_depth > 0:
        _pending.append(signum)   # raised when the critical section ends
        return
    _raise_for(signum)


@contextlib.contextmanager
def critical() -> Iterator[None]:
    """Hold handled signals until the block is done, then raise for the first one held."""
    global _critical_depth
    _critical_depth += 1
    try:
        yield
    finally:
        _critical_depth -= 1
        if _critical_depth == 0 and _pending:
            signum = _pending[0]
            _pending.clear()
            _raise_for(signum)


@contextlib.contextmanager
def handle_signals() -> Iterator[None]:
    """Within the block, SIGINT raises KeyboardInterrupt and SIGTERM / SIGHUP raise Terminated
    (both deferred inside :func:`critical`); the previous handlers come back afterwards.

    Only the main thread can set handlers; elsewhere the block changes nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _on_signal) for s in HANDLED_SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists but not ours (EPERM)
        return True
    return True


def remove_stale_stages(out_dir: Path) -> list[Path]:
    """Remove staging folders in out_dir left by runs that were SIGKILLed (their pid is gone)."""
    removed = []
    for d in Path(out_dir).glob(STAGE_PREFIX + "*"):
        pid_text = d.name[len(STAGE_PREFIX):].split("-", 1)[0]
        if d.is_dir() and pid_text.isdigit() and int(pid_text) != os.getpid() \
                and not _pid_alive(int(pid_text)):
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
    return removed


def _read_manifest(out_dir: Path) -> list[str]:
    try:
        names = json.loads((out_dir / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    if not isinstance(names, list):
        return []
    safe = []
    for n in names:  # never touch anything outside out_dir, whatever the manifest says
        if isinstance(n, str) and n and not Path(n).is_absolute() and ".." not in Path(n).parts:
            safe.append(n)
    return safe


class StagedOutput:
    """A staging folder inside ``out_dir``; ``commit()`` moves its files over ``out_dir``'s."""

    def __init__(self, out_dir: Path):
        self.out_dir = Path(out_dir)
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            remove_stale_stages(self.out_dir)
            self.stage = Path(tempfile.mkdtemp(prefix=f"{STAGE_PREFIX}{os.getpid()}-",
                                               dir=self.out_dir))
        except OSError as exc:
            raise InputError(f"cannot write outputs into {self.out_dir}: "
                             f"{exc.strerror or exc}") from None

    def path(self, name: str) -> Path:
        p = self.stage / name
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def commit(self) -> list[Path]:
        """Move every staged file into out_dir and drop the previous run's leftovers, as one
        step as far as SIGINT / SIGTERM go; remove the stage. Returns the files written."""
        with critical():
            old = _read_manifest(self.out_dir)
            moved, names = [], []
            for src in sorted(self.stage.rglob("*")):
                if src.is_file():
                    rel = src.relative_to(self.stage)
                    dst = self.out_dir / rel
                    dst.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(src, dst)
                    moved.append(dst)
                    names.append(rel.as_posix())
            write_text_atomic(self.out_dir / MANIFEST, json.dumps(names, indent=0) + "\n")
            for name in sorted(set(old) - set(names)):
                stale = self.out_dir / name
                if stale.is_file() and not stale.is_symlink():
                    stale.unlink()
                    _remove_empty_parents(stale.parent, self.out_dir)
            shutil.rmtree(self.stage, ignore_errors=True)
        return moved

    def discard(self) -> None:
        with critical():
            shutil.rmtree(self.stage, ignore_errors=True)

    def __enter__(self) -> "StagedOutput":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self.stage.exists():
            self.discard()


def _remove_empty_parents(d: Path, root: Path) -> None:
    root = root.resolve()
    d = d.resolve()
    while d != root and root in d.parents:
        try:
            d.rmdir()
        except OSError:
            return
        d = d.parent


def write_text_atomic(path: Path, text: str) -> None:
    """Write text to path through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        replace_new_file(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
