"""Atomic outputs: a run writes a complete generation and switches DIR to it in one rename.

``StagedOutput(DIR)`` takes DIR's lock, removes what killed runs left (under the lock: no run is
active), and makes a hidden generation folder ``DIR/.dualweld/gen-<id>`` (``.stage``) that the
run fills through ``.path(name)``. ``commit()`` fsyncs it and makes it current with one atomic
rename; each top-level output ``DIR/<name>`` is a link of the tool into the current generation
(``DIR/report.json``, ``DIR/plots/x.png`` read as plain paths). After any kill, failure or
concurrent run, DIR reads as exactly the previous run's outputs or exactly the new run's; names
the new run did not write are gone with the old generation; files the tool did not write are
never touched, and no link the tool did not make is followed (see :mod:`.generation` for the
layout and the proof, :mod:`.outlock` for the lock, :mod:`.outdir` for the checks before work).

A run that fails or is interrupted before ``commit`` discards its generation: SIGINT raises
KeyboardInterrupt, SIGTERM / SIGHUP raise :class:`~dualweld_sim.errors.Terminated` once
:func:`handle_signals` is active, as in the CLI, and ``commit`` holds them (:func:`critical`)
until it is done. A failure inside ``commit`` before the switch rolls back (DIR unchanged); after
the switch only the removal of the old generation remains, and a failure there is left to the
next run.
"""
from __future__ import annotations

import contextlib
import logging
import os
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

from ..errors import InputError, Terminated
from . import generation as gen

log = logging.getLogger(__name__)

#: DIR-relative path of the committed generation's list of files (for people)
MANIFEST = f"{gen.TOOL_DIR}/{gen.CURRENT}/{gen.MANIFEST_NAME}"
#: the signals a run turns into exceptions (and holds during a commit)
HANDLED_SIGNALS = tuple(s for s in (getattr(signal, "SIGINT", None),
                                    getattr(signal, "SIGTERM", None),
                                    getattr(signal, "SIGHUP", None)) if s is not None)

_critical_depth = 0
_pending: list[int] = []
_handling = False
#: every handled signal received in the current handle_signals block: an exception raised in
#: code that swallows BaseException (trimesh's optional imports do) is raised again from here
_seen: list[int] = []
T = TypeVar("T")


def signal_seen() -> int | None:
    """The first handled signal received within the current :func:`handle_signals` block, if
    any: one whose exception some library swallowed still ends the run (the CLI checks)."""
    return _seen[0] if _seen else None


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
    _seen.append(signum)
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
    global _handling
    previous = {s: signal.signal(s, _on_signal) for s in HANDLED_SIGNALS}
    was, _handling = _handling, True
    seen = list(_seen)
    _seen.clear()
    try:
        yield
    finally:
        _handling = was
        _seen[:] = seen
        for s, h in previous.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)


#: how often (s) the main thread wakes while a worker runs a long call (the signal latency)
_POLL_S = 0.05
_workers: list[threading.Thread] = []


def interruptible(fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)``, run so that SIGINT / SIGTERM take effect within ~0.1 s even
    while it is inside one long C call (qhull, V-HACD, LAPACK, FITPACK), which Python's signal
    handlers cannot interrupt: in the main thread, with :func:`handle_signals` active, ``fn``
    runs in a daemon worker thread while the main thread waits in short timeouts, so the handler
    runs and its exception propagates from here; the worker is abandoned (it holds nothing the
    exit path needs, and :func:`abandoned_workers` tells the CLI to exit without waiting for it).
    Elsewhere (another thread, no handlers installed) ``fn`` simply runs. Returns or raises what
    ``fn`` does."""
    if threading.current_thread() is not threading.main_thread() or not _handling:
        return fn(*args, **kwargs)
    box: dict[str, Any] = {}

    def work() -> None:
        try:
            box["value"] = fn(*args, **kwargs)
        except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
            box["error"] = exc

    t = threading.Thread(target=work, name=f"dualweld-{getattr(fn, '__name__', 'work')}",
                         daemon=True)
    _workers.append(t)
    t.start()
    while t.is_alive():
        t.join(_POLL_S)   # a signal's handler runs here, between two waits
    _workers.remove(t)
    if _seen and _critical_depth == 0:
        _raise_for(_seen[0])   # received while the worker ran, or swallowed by a library
    if "error" in box:
        raise box["error"]
    return box["value"]


def abandoned_workers() -> bool:
    """Whether a worker of :func:`interruptible` is still running (a signal left it)."""
    return any(t.is_alive() for t in _workers)


class StagedOutput:
    """A new generation of DIR's outputs; ``commit()`` makes it DIR's current one atomically.

    Holds DIR's lock from construction to the end of ``commit()`` / ``discard()`` (a run that
    finds it held waits up to DUALWELD_LOCK_WAIT_S, default 600 s, then raises InputError).
    """

    def __init__(self, out_dir: Path, lock_wait_s: float | None = None):
        self.out_dir = Path(out_dir)
        self._dfd = self._tfd = self._lock = None
        self._gen: str | None = None
        self._external: list[tuple[str, Path]] = []   # (temporary file, destination)
        try:
            self._open(lock_wait_s)
        except OSError as exc:
            self._close()
            raise InputError(f"cannot write outputs into {self.out_dir}: "
                             f"{exc.strerror or exc}") from None
        except BaseException:
            self._close()
            raise

    def _open(self, lock_wait_s: float | None) -> None:
        from . import outdir, outlock

        self.out_dir.mkdir(parents=True, exist_ok=True)
        self._real = outdir.real_dir(self.out_dir)
        if gen.TOOL_DIR in self._real.parts:
            raise InputError(f"--out {self.out_dir}: is inside a {gen.TOOL_DIR} folder")
        self._dfd = os.open(self._real, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        self._tfd = gen.open_tool_dir(self._dfd, self.out_dir, create=True)
        self._lock = outlock.acquire(self._tfd, self.out_dir,
                                     outlock.wait_s() if lock_wait_s is None else lock_wait_s)
        current = gen.read_current(self._tfd, self.out_dir)
        try:
            gen.remove_leftovers(self._tfd, keep={current} if current else set())
        except OSError as exc:
            log.warning("could not remove what an earlier run left in %s: %s", self.out_dir,
                        exc.strerror or exc)
        name = gen.new_gen_name()
        os.mkdir(name, 0o777, dir_fd=self._tfd)
        self._gen = name
        self.stage = self._real / gen.TOOL_DIR / name

    def path(self, name: str) -> Path:
        """``name`` (relative, POSIX) inside the generation; its folders are made."""
        rel = Path(name)
        if rel.is_absolute() or not rel.parts or ".." in rel.parts or gen.reserved(rel.parts[0]):
            raise ValueError(f"not an output name: {name!r}")
        p = self.stage / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def add_file(self, dest: Path, text: str) -> None:
        """Write ``text`` to ``dest`` together with the outputs (for --junit): staged as an
        output when ``dest`` is directly in DIR; else written now to a temporary file beside
        ``dest`` (fsynced) and renamed onto it right after the switch (a kill between the two
        renames leaves the previous ``dest`` and that temporary file)."""
        dest = Path(dest)
        parent = Path(os.path.realpath(dest.parent))
        if parent == self._real:
            self.path(dest.name).write_text(text, encoding="utf-8")
            return
        if self._real in parent.parents or gen.TOOL_DIR in parent.parts or \
                gen.reserved(dest.name):
            raise InputError(f"--junit {dest}: overlaps --out {self.out_dir}'s files")
        parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.dualweld-", suffix=".tmp", dir=parent)
        self._external.append((tmp, parent / dest.name))
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)

    def commit(self) -> list[Path]:
        """Make the generation DIR's current one (see the module): returns DIR/<file> for
        each file written. Signals are held until it is done."""
        if self._gen is None:
            raise RuntimeError("commit after commit or discard")
        dfd, tfd, new = self._dfd, self._tfd, self._gen
        with critical():
            made: list[str] = []
            old = None
            try:
                files = gen.seal(tfd, new)
                gen.write_manifest(tfd, new, files)
                top = sorted({f.split("/", 1)[0] for f in files} - {gen.MANIFEST_NAME})
                old = gen.read_current(tfd, self.out_dir)
                made = gen.add_links(dfd, top, self.out_dir)
                os.fsync(dfd)
                gen.switch(tfd, new)                       # the one step readers see
                for tmp, dest in self._external:
                    os.replace(tmp, dest)
                    _fsync_dir(dest.parent)
            except BaseException:
                self._roll_back(old, made)
                raise
            self._gen = None
            self._external = []
            self._tidy(set(top), old)
            self._close()
        return [self.out_dir / f for f in files if f != gen.MANIFEST_NAME]

    def _roll_back(self, old: str | None, made: list[str]) -> None:
        """A commit failed: make ``old`` current again if the switch happened, then drop the
        new generation. If DIR cannot be switched back, it keeps the new (complete) set."""
        try:
            if gen.read_current(self._tfd, self.out_dir) == self._gen:
                gen.switch(self._tfd, old)
            gen.remove_links(self._dfd, made)
        except (OSError, InputError) as exc:
            log.warning("commit into %s failed and could not be undone (%s); it holds a "
                        "complete set", self.out_dir, exc)
            self._gen = None                       # current, or a leftover the next run removes
        self._drop()

    def _tidy(self, top: set[str], old: str | None) -> None:
        """After the switch: unlink the links the new generation does not use and remove the
        old generation. A failure here leaves DIR reading as the new set; the next run tidies."""
        try:
            gen.remove_links(self._dfd, gen.stale_links(self._dfd, top))
            os.fsync(self._dfd)
            if old is not None:
                gen.remove_generation(self._tfd, old)
        except OSError as exc:
            log.warning("outputs committed; could not remove the previous run's files in %s "
                        "(%s): the next run will", self.out_dir, exc.strerror or exc)

    def _drop(self) -> None:
        """Remove the uncommitted generation and temporary files; release the lock."""
        if self._gen is not None and self._tfd is not None:
            try:
                gen.remove_generation(self._tfd, self._gen)
            except OSError as exc:
                log.warning("could not remove %s: %s (the next run will)", self.stage, exc)
        self._gen = None
        for tmp, _ in self._external:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        self._external = []
        self._close()

    def _close(self) -> None:
        from . import outlock

        if self._lock is not None:
            outlock.release(self._lock)
            self._lock = None
        for attr in ("_tfd", "_dfd"):
            fd = getattr(self, attr)
            if fd is not None:
                os.close(fd)
                setattr(self, attr, None)

    def discard(self) -> None:
        with critical():
            self._drop()

    def __enter__(self) -> "StagedOutput":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._gen is not None or self._lock is not None:
            self.discard()


def _fsync_dir(d: Path) -> None:
    fd = os.open(d, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_text_atomic(path: Path, text: str) -> None:
    """Write text to path through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        replace_new_file(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
