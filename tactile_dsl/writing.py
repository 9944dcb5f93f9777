"""Output files written whole or not at all, and the system's reason when they cannot be.

A file a command leaves (a summary, a taught skill, a report) is either the whole of what was
meant or absent: :func:`write_whole` writes a temporary file beside it and renames it into
place, so that a full disk or a failed write never leaves a torn file, nor replaces an earlier
one with half of a new one. :func:`check_directory` proves a directory takes new files before a
command starts on work it could not keep (a robot's motion, a teaching's fit).

Every failure is a :class:`~tactile_dsl.errors.TskillError` naming the path and the system's
reason (:func:`os_reason`), never a bare ``OSError``.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from pathlib import Path

from .errors import TskillError

__all__ = ["check_directory", "os_reason", "write_whole"]


def _read_umask() -> int:
    mask = os.umask(0)  # the only portable way to read it: set and put back, once, at import
    os.umask(mask)
    return mask


_UMASK = _read_umask()


def os_reason(exc: OSError) -> str:
    """The system's reason for ``exc`` as a user reads it (``No space left on device``)."""
    return exc.strerror or str(exc)


def check_directory(path: Path, shown: Path | str | None = None, *, create: bool = True) -> None:
    """Raise a :class:`TskillError` unless ``path`` is a directory a file can be created in
    (made, with its parents, when ``create``). The check creates a file: permission bits, a
    read-only file system and a path through a regular file all fail it, as a later write would
    (root passes permission bits, as its writes do). ``shown``: the path as messages name it."""
    shown = path if shown is None else shown
    try:
        if create:
            path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except FileExistsError:  # (made with its parents: the path itself is not a directory)
        raise TskillError(f"{shown}: is not a directory") from None
    except OSError as exc:
        raise TskillError(f"{shown}: cannot write into this directory: {os_reason(exc)}") from None


def write_whole(path: Path, data: str | bytes, what: str, shown: Path | str | None = None) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` whole, or raise a :class:`TskillError`
    ``"{shown}: cannot write the {what}: {reason}"`` and leave ``path`` as it was."""
    raw = data.encode("utf-8") if isinstance(data, str) else data
    shown = path if shown is None else shown
    tmp: str | None = None
    try:
        if path.is_dir():
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(path))
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())  # a file system that reports a full disk only at writeback
        os.chmod(tmp, 0o666 & ~_UMASK)  # as open() would have made it (mkstemp: 0o600)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise TskillError(f"{shown}: cannot write the {what}: {os_reason(exc)}") from None
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
