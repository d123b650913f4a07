"""The lock between runs writing into one DIR: ``flock(2)`` on ``DIR/.dualweld/lock``.

A run holds it from the moment it makes its generation folder until its commit (or discard) is
over, so no two runs make, switch to or remove generations at once. flock is kept by the kernel
for the open file, whatever PID namespace or container the holder runs in, and dies with it: a
SIGKILLed run's lock is free at once, and a generation folder that is not current while we hold
the lock belongs to no live run. The lock file is never removed (a removed lock file would let a
later run lock a new file while an older one still holds the old).
"""
from __future__ import annotations

import fcntl
import logging
import os
import time
from pathlib import Path

from ..errors import InputError

log = logging.getLogger(__name__)

LOCK_NAME = "lock"
#: how long a finished run waits for another run's commit before giving up (exit 2)
DEFAULT_WAIT_S = 600.0
_POLL_S = 0.05


def busy_message(shown: Path) -> str:
    return (f"--out {shown}: another dualweld run is writing into it (it holds "
            f"{shown}/.dualweld/lock); wait for it to finish or pick another --out")


def wait_s() -> float:
    """DUALWELD_LOCK_WAIT_S (seconds, >= 0) or the default."""
    text = os.environ.get("DUALWELD_LOCK_WAIT_S")
    try:
        value = float(text) if text else DEFAULT_WAIT_S
    except ValueError:
        raise InputError(f"DUALWELD_LOCK_WAIT_S={text!r}: expected seconds") from None
    if not value >= 0.0:
        raise InputError(f"DUALWELD_LOCK_WAIT_S={text!r}: expected seconds >= 0")
    return value


def acquire(tool_fd: int, shown: Path, timeout_s: float) -> int:
    """Open (create) the lock file in the tool folder and take it exclusively, polling up to
    ``timeout_s`` (signals still interrupt the wait). Returns the fd that holds it."""
    fd = os.open(LOCK_NAME, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666,
                 dir_fd=tool_fd)
    t_end = time.monotonic() + timeout_s
    waited = False
    try:
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return fd
            except BlockingIOError:
                if not waited:
                    log.warning("waiting for another dualweld run writing into %s", shown)
                    waited = True
                if time.monotonic() >= t_end:
                    raise InputError(busy_message(shown) + f" (waited {timeout_s:.0f} s; "
                                     "nothing written)") from None
                time.sleep(_POLL_S)
    except BaseException:
        os.close(fd)
        raise


def release(fd: int) -> None:
    try:
        fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def is_held(tool_fd: int) -> bool:
    """Whether a run holds the lock now (creates nothing; False when there is no lock file)."""
    try:
        fd = os.open(LOCK_NAME, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=tool_fd)
    except FileNotFoundError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)  # closing drops the probe's lock
    return False
