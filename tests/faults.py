"""Output faults made without root: a disk that fills after a budget of bytes.

:class:`FullFile` is a real file whose writes past its room write what fits and then raise
``OSError(ENOSPC)``, as the kernel's ``write`` does on a full disk; :func:`fill_disk` puts it
under the recording's header and, optionally, under every file written whole (the summary, a
taught skill, a report: :func:`tactile_dsl.writing.write_whole`), and the same budget under the
recording's writer process (its ``write_all``, which the forked process inherits patched).
"""

from __future__ import annotations

import errno
import io
import json
import os
import re
from typing import Any

import pytest

from tactile_dsl import recording, recording_writer, writing

NO_SPACE = os.strerror(errno.ENOSPC)  # 'No space left on device'


class FullFile(io.FileIO):
    """A file with ``room`` bytes left for it on its disk."""

    def __init__(self, file: str | int, mode: str, room: int) -> None:
        super().__init__(file, mode)
        self.room = room

    def write(self, b: Any) -> int:
        data = memoryview(b).cast("B")
        if self.room <= 0 and len(data):
            raise OSError(errno.ENOSPC, NO_SPACE, str(self.name))
        n = super().write(data[: self.room])
        self.room -= n
        return n


def fill_disk(
    monkeypatch: pytest.MonkeyPatch, recording_room: int, whole_files_room: int | None = None
) -> None:
    """The recording gets ``recording_room`` bytes; with ``whole_files_room``, each file written
    whole gets that many."""

    def open_recording(path: Any, mode: str, buffering: int = -1) -> FullFile:
        return FullFile(os.fspath(path), mode, recording_room)

    monkeypatch.setattr(recording, "open", open_recording, raising=False)
    real_write_all = recording_writer.write_all

    def write_all(fd: int, data: bytes) -> None:  # in the writer process, forked with it
        left = recording_room - os.fstat(fd).st_size
        if left < len(data):
            real_write_all(fd, data[: max(left, 0)])
            raise OSError(errno.ENOSPC, NO_SPACE)
        real_write_all(fd, data)

    monkeypatch.setattr(recording_writer, "write_all", write_all)
    if whole_files_room is not None:
        real = os.fdopen
        room = whole_files_room

        def fdopen(fd: int, mode: str = "r", *args: Any, **kwargs: Any) -> Any:
            if "w" not in mode:
                return real(fd, mode, *args, **kwargs)
            return io.BufferedWriter(FullFile(fd, mode, room))  # as os.fdopen's "wb" is

        monkeypatch.setattr(writing.os, "fdopen", fdopen)


def summary_in(text: str) -> dict[str, Any]:
    """The summary a message gives as JSON after 'the summary follows as JSON:'."""
    at = text.index("the summary follows as JSON:\n") + len("the summary follows as JSON:\n")
    obj, _ = json.JSONDecoder().raw_decode(text[at:])
    assert isinstance(obj, dict)
    return obj


def rows_kept(text: str) -> int:
    """The rows a message says the recording keeps."""
    m = re.search(r"the recording keeps its first (\d+) rows", text)
    assert m is not None, text
    return int(m.group(1))
