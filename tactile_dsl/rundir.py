"""A run's output directory, written by one run at a time, never mixed with an earlier run.

``tskill run`` and ``tskill record`` write ``recording.tsrec``, ``summary.json`` and a plot into
their directory. :class:`RunDirectory` holds it for one run:

- a second run into the same directory while the first is writing is refused, naming the
  first one's PID (:func:`~tactile_dsl.dirlock.lock_directory`);
- the files of an earlier, finished run are moved aside, into ``DIR.previous/`` (which keeps
  only the latest earlier run), before the new run writes anything: the directory then holds
  one run's files, never a mix (no stale ``plot.svg`` beside a new ``plot.png``). Files that
  are not a run's are left where they are;
- before the run connects to its robot, the directory is proved to take new files (a
  read-only directory or file system, a path through a file: refused, nothing moved) and no
  name a run writes is taken by something that is not a file (a directory ``summary.json``).
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from types import TracebackType

from .dirlock import LOCK_NAME, lock_directory, unlock_directory
from .errors import TskillError
from .writing import check_directory, os_reason

__all__ = ["LOCK_NAME", "RUN_FILES", "RunDirectory"]

RUN_FILES = ("recording.tsrec", "summary.json", "plot.png", "plot.svg")
_WHAT = {"recording.tsrec": "recording", "summary.json": "summary", "plot.png": "plot"}
_WHAT["plot.svg"] = "plot"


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
        except FileExistsError:  # (exist_ok: the path itself is not a directory)
            raise TskillError(f"{self.shown}: is not a directory; give a run directory") from None
        except OSError as exc:
            raise TskillError(
                f"{self.shown}: cannot create the run directory: {os_reason(exc)}"
            ) from None
        check_directory(self.path, self.shown, create=False)  # (the lock file may exist already)
        self._fd = lock_directory(self.path, self.shown, "tskill run")
        taken = [
            n for n in RUN_FILES if os.path.lexists(self.path / n) and not (self.path / n).is_file()
        ]
        if taken:
            self.__exit__(None, None, None)
            what = "a directory" if (self.path / taken[0]).is_dir() else "not a regular file"
            raise TskillError(
                f"{self.shown}/{taken[0]}: is {what}, where the run writes its "
                f"{_WHAT[taken[0]]}; remove it or give another --out"
            )
        try:
            self._move_earlier_run_aside()
        except OSError as exc:
            self.__exit__(None, None, None)
            raise TskillError(
                f"{self.shown}: cannot move the earlier run aside to {self.previous}: "
                f"{os_reason(exc)}"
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
        if fd is not None:
            unlock_directory(fd)
