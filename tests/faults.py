"""Output faults made without root: a disk that fills after a budget of bytes.

:class:`FullFile` is a real file whose writes past its room write what fits and then raise
``OSError(ENOSPC)``, as the kernel's ``write`` does on a full disk; :func:`fill_disk` puts it
under the recording's header and, optionally, under every file written whole (the summary, a
taught skill, a report: :func:`tactile_dsl.writing.write_whole`), and the same budget under the
recording's writer process (its ``write_all``, in a writer started afresh through its command,
in a forked one inherited).
"""

from __future__ import annotations

import errno
import io
import json
import os
import re
from pathlib import Path
from typing import Any

import pytest

from tactile_dsl import recording, recording_writer, writing

from .full_writer import with_room

NO_SPACE = os.strerror(errno.ENOSPC)  # 'No space left on device'
ROOT = Path(__file__).resolve().parent.parent  # the repository: where ``tests`` imports from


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
    # the writer: started afresh, its write_all wrapped by writer_with_room; forked (a ring
    # without a memfd), it inherits this process's wrapped one
    real_argv = recording_writer.writer_argv

    def writer_argv(spec: str) -> list[str]:
        python, *_ = real_argv(spec)
        code = (
            f"import sys; sys.path.insert(0, {str(ROOT)!r}); "
            f"from tests.full_writer import run_with_room; run_with_room({recording_room})"
        )
        return [python, "-c", code, spec]

    monkeypatch.setattr(recording_writer, "writer_argv", writer_argv)
    monkeypatch.setattr(recording_writer, "write_all", with_room(recording_room))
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
