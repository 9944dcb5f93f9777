"""A run's output directory, written by one run at a time, never mixed with an earlier run.

``tskill run`` and ``tskill record`` write ``recording.tsrec``, ``summary.json`` and a plot into
their directory. :class:`RunDirectory` holds it for one run:

- a second run into the same directory while the first is writing is refused, naming the
  first one's PID (an advisory ``flock`` on ``.tskill.lock``, released by the kernel when its
  process ends, however it ends: the file a killed run leaves holds no lock);
- the files of an earlier, finished run are moved aside, into ``DIR.previous/`` (which keeps
  only the latest earlier run), before the new run writes anything: the directory then holds
  one run's files, never a mix (no stale ``plot.svg`` beside a new ``plot.png``). Files that
  are not a run's are left where they are.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path
from types import TracebackType

from .errors import TskillError

__all__ = ["LOCK_NAME", "RUN_FILES", "RunDirectory"]

LOCK_NAME = ".tskill.lock"
RUN_FILES = ("recording.tsrec", "summary.json", "plot.png", "plot.svg")


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc)


class RunDirectory:
    """``with RunDirectory(path) as out:`` holds ``path`` for one run (see the module)."""

    def __init__(self, path: Path) -> None:
        self.shown = path  # as the user gave it, for messages
        self.path = path.resolve()  # '.' and 'x/..' have a name, and a sibling for the previous
        self._fd: int | None = None

    @property
    def previous(self) -> Path:
        """Where an earlier run's files are moved."""
        return self.path.with_name(self.path.name + ".previous")

    def __enter__(self) -> Path:
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise TskillError(
                f"{self.shown}: cannot create the run directory: {_why(exc)}"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 64).decode("ascii", "replace").strip() or "unknown"
            os.close(fd)
            raise TskillError(
                f"{self.shown}: another tskill run (PID {holder}) is writing into this directory; "
                "wait for it to end or give another --out"
            ) from None
        self._fd = fd
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        try:
            self._move_earlier_run_aside()
        except OSError as exc:
            self.__exit__(None, None, None)
            raise TskillError(
                f"{self.shown}: cannot move the earlier run aside to {self.previous}: {_why(exc)}"
            ) from None
        return self.path

    def _move_earlier_run_aside(self) -> None:
        earlier = [self.path / n for n in RUN_FILES if (self.path / n).is_file()]
        if not earlier:
            return
        prev = self.previous
        prev.mkdir(exist_ok=True)
        for name in RUN_FILES:  # the previous run before that one is dropped
            with contextlib.suppress(FileNotFoundError):
                (prev / name).unlink()
        for f in earlier:
            f.rename(prev / f.name)

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        fd, self._fd = self._fd, None
        if fd is None:
            return
        # the lock file stays (unlinking it would let a run waiting on it and a new one each
        # lock a file of their own); emptied, it names no holder
        with contextlib.suppress(OSError):
            os.ftruncate(fd, 0)
            fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
