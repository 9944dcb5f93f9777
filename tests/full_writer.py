"""The recording's writer on a disk with a budget of bytes, for :func:`tests.faults.fill_disk`:
imported by a writer started afresh (so it imports no more than the writer itself needs)."""

from __future__ import annotations

import errno
import os
import sys
from collections.abc import Callable

from tactile_dsl import recording_writer

NO_SPACE = os.strerror(errno.ENOSPC)  # 'No space left on device'


def with_room(room: int) -> Callable[[int, bytes], None]:
    """``recording_writer.write_all`` on a file that may grow to ``room`` bytes: a write past
    it writes what fits and raises ENOSPC."""
    real = recording_writer.write_all

    def write_all(fd: int, data: bytes) -> None:
        left = room - os.fstat(fd).st_size
        if left < len(data):
            real(fd, data[: max(left, 0)])
            raise OSError(errno.ENOSPC, NO_SPACE)
        real(fd, data)

    return write_all


def run_with_room(room: int) -> None:
    """The writer process's ``main``, on a disk with ``room`` bytes for its file."""
    recording_writer.write_all = with_room(room)  # type: ignore[assignment]
    sys.exit(recording_writer.main(sys.argv[1:]))
