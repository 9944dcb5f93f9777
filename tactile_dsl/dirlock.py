"""A directory held by one process: an advisory ``flock`` on its ``.tskill.lock``, which names
the holder's PID, released by the kernel when the process ends however it ends (a killed
holder leaves a file that holds no lock). Used by a run's directory and a sweep's."""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

from .errors import TskillError
from .writing import os_reason

__all__ = ["LOCK_NAME", "lock_directory", "unlock_directory"]

LOCK_NAME = ".tskill.lock"


def lock_directory(path: Path, shown: Path | str, what: str) -> int:
    """Hold ``path`` (an existing directory) for this process; returns the lock's descriptor.
    Raises :class:`~tactile_dsl.errors.TskillError` naming the holder when another process
    holds it (``what``: who writes there, for the message)."""
    try:
        fd = os.open(path / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise TskillError(
            f"{shown}/{LOCK_NAME}: cannot open the directory's lock: {os_reason(exc)}"
        ) from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.read(fd, 64).decode("ascii", "replace").strip() or "unknown"
        os.close(fd)
        raise TskillError(
            f"{shown}: another {what} (PID {holder}) is writing into this directory; wait for "
            "it to end or give another --out"
        ) from None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
    except OSError as exc:  # a full disk
        unlock_directory(fd)
        raise TskillError(
            f"{shown}/{LOCK_NAME}: cannot write the directory's lock: {os_reason(exc)}"
        ) from None
    return fd


def unlock_directory(fd: int) -> None:
    """Let go of a directory :func:`lock_directory` held. The lock file stays (unlinking it
    would let a process waiting on it and a new one each lock a file of their own); emptied, it
    names no holder."""
    with contextlib.suppress(OSError):
        os.ftruncate(fd, 0)
        fcntl.flock(fd, fcntl.LOCK_UN)
    os.close(fd)
