"""The run recording: every control step, streamed to disk so that nothing is lost.

Format (``recording.tsrec``): one line of JSON (the header: columns, units, the skill, the task
frame, primitive ids), then rows of little-endian float64, one per control step, appended in
chunks and flushed at least every ``flush_every`` steps (100 ms of a 1 kHz run). A process killed
mid-run leaves a file whose complete rows all read back. The reader, which checks a file's
header and rows and reads around what is damaged, is :mod:`tactile_dsl.recording_reader`.

Poses, twists and wrenches are in the task frame (the skill's frame), quaternions (w, x, y, z).
"""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, NoReturn

import numpy as np

from .compiled import FloatArray
from .errors import TskillError
from .writing import os_reason, write_whole

__all__ = [
    "BASE_COLUMNS",
    "CSV_COLUMNS",
    "FORMAT",
    "RECORDING_NAME",
    "Damage",
    "Recording",
    "RecordingWriteError",
    "RecordingWriter",
    "write_csv",
]

FORMAT = "tskill-recording/1"
RECORDING_NAME = "recording.tsrec"

BASE_COLUMNS: tuple[str, ...] = (
    "t",
    "x", "y", "z", "qw", "qx", "qy", "qz",
    "vx", "vy", "vz", "wx", "wy", "wz",
    "fx", "fy", "fz", "mx", "my", "mz",
    "fd_x", "fd_y", "fd_z", "fd_mx", "fd_my", "fd_mz",
    "xd_x", "xd_y", "xd_z",
    "tau1", "tau2", "tau3", "tau4", "tau5", "tau6", "tau7",
    "primitive", "mu", "rho",
)  # fmt: skip
CSV_COLUMNS: tuple[str, ...] = (
    "t", "x", "y", "z", "qw", "qx", "qy", "qz", "fx", "fy", "fz", "mx", "my", "mz",
    "fd_x", "fd_y", "fd_z", "primitive", "mu", "rho",
)  # fmt: skip
UNITS = {
    "t": "s", "x": "m", "y": "m", "z": "m", "vx": "m/s", "vy": "m/s", "vz": "m/s",
    "wx": "rad/s", "wy": "rad/s", "wz": "rad/s", "fx": "N", "fy": "N", "fz": "N",
    "mx": "Nm", "my": "Nm", "mz": "Nm", "fd_x": "N", "fd_y": "N", "fd_z": "N",
    "fd_mx": "Nm", "fd_my": "Nm", "fd_mz": "Nm", "xd_x": "m", "xd_y": "m", "xd_z": "m",
    "primitive": "index", "mu": "-", "rho": "-",
}  # fmt: skip


class RecordingWriteError(TskillError):
    """The recording could not be written (a full disk, the file or its directory removed):
    ``path`` the file, ``reason`` the system's reason."""

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(f"{path}: cannot write the recording: {reason}")
        self.path, self.reason = path, reason


class RecordingWriter:
    """Appends rows; ``row`` is a preallocated buffer the caller fills, then ``commit``s.

    Written through an unbuffered file: what the file holds is exactly what the writes
    returned, so that after a failed write its complete rows are known (:attr:`rows_kept`) and
    read back. The first failure (an ``OSError``, or the file found unlinked at a flush: its
    directory removed) closes the file and raises :class:`RecordingWriteError`; nothing is
    written after it.
    """

    def __init__(
        self, path: Path, header: dict[str, Any], columns: Sequence[str], flush_every: int = 100
    ) -> None:
        self.path = path
        self.columns = tuple(columns)
        self.row = np.zeros(len(self.columns))
        self._buf = np.zeros((flush_every, len(self.columns)), dtype="<f8")  # the file's layout
        self._n = 0
        self.rows_written = 0
        self.rows_kept = 0  # complete rows on disk once closed (fewer than written on a failure)
        self.error: RecordingWriteError | None = None
        head = {
            "format": FORMAT,
            "columns": list(self.columns),
            "units": {c: UNITS.get(c, "") for c in self.columns},
            **header,
        }
        line = json.dumps(head).encode("utf-8") + b"\n"
        self._head_bytes = len(line)
        self._file: IO[bytes] | None = None
        try:
            self._file = open(path, "wb", buffering=0)  # noqa: SIM115 (closed in close())
        except OSError as exc:
            raise RecordingWriteError(path, os_reason(exc)) from None
        self._write(line)

    def _write(self, data: bytes | memoryview) -> None:
        f = self._file
        assert f is not None
        view = memoryview(data).cast("B")
        try:
            while view:  # a write may take part of it (a file size limit, a nearly full disk)
                n = f.write(view) or 0
                if n == 0:
                    raise OSError(errno.EIO, "the file took no more bytes")
                view = view[n:]
            removed = os.fstat(f.fileno()).st_nlink == 0
        except OSError as exc:
            self._fail(os_reason(exc))
        if removed:
            self._fail("the file was removed while the run wrote it (its directory deleted?)")

    def _fail(self, reason: str) -> NoReturn:
        self.error = RecordingWriteError(self.path, reason)
        self._n = 0
        self._close_file()
        raise self.error

    def _close_file(self) -> None:
        f, self._file = self._file, None
        if f is None:
            return
        with contextlib.suppress(OSError):
            st = os.fstat(f.fileno())
            kept = st.st_size - self._head_bytes if st.st_nlink else 0
            self.rows_kept = max(kept, 0) // self._buf.itemsize // len(self.columns)
        with contextlib.suppress(OSError):
            f.close()

    def commit(self) -> None:
        self._buf[self._n] = self.row
        self._n += 1
        if self._n == len(self._buf):
            self.flush()

    def flush(self) -> None:
        """Write the rows buffered; raises :class:`RecordingWriteError` (see the class)."""
        if self._file is None or self._n == 0:
            return
        self._write(self._buf[: self._n].data)  # the rows as they lie, no copy
        self.rows_written += self._n
        self._n = 0

    def close(self) -> None:
        """Flush and close (idempotent); raises :class:`RecordingWriteError` when the last rows
        cannot be written (the file is closed either way)."""
        try:
            self.flush()
        finally:
            self._close_file()


@dataclass(frozen=True, slots=True)
class Damage:
    """One kind of damage found in a recording, and what the reader did about it (the rules:
    :mod:`tactile_dsl.recording_reader`).

    ``where`` is ``header.FIELD`` or ``row N``; rows are counted from 0, the first row after the
    header; ``row`` is that first damaged row (None for the header), ``rows`` how many rows the
    damage affects (skipped, ignored, or kept with the field marked, as ``message`` says).
    """

    path: str
    where: str
    message: str
    row: int | None = None
    rows: int = 0

    def format(self) -> str:
        """The one-line warning ``path: where: warning: message``."""
        return f"{self.path}: {self.where}: warning: {self.message}"


@dataclass(frozen=True)
class Recording:
    """A recording as read: the header (less the fields the reader found unusable), the rows
    that read back whole (in file order, t increasing where there is a t), and what was
    damaged (``damage``, empty for a sound file)."""

    path: Path
    header: dict[str, Any]
    data: FloatArray  # (rows, columns)
    damage: tuple[Damage, ...] = ()

    @property
    def columns(self) -> list[str]:
        return list(self.header["columns"])

    def column(self, name: str) -> FloatArray:
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise TskillError(f"{self.path}: no column '{name}' in the recording") from None

    @property
    def primitive_ids(self) -> list[str]:
        return list(self.header.get("primitives", []))


def write_csv(recording: Recording, out: Path) -> int:
    """The CSV of ``tskill export``: :data:`CSV_COLUMNS` plus the task-state columns.

    The primitive by its id (as a number where the header names no primitive of that index), μ
    as 0 or 1 (``nan`` where the reader marked it), other values as ``repr`` of the float;
    written whole (raises :class:`~tactile_dsl.errors.TskillError` when it cannot be)."""
    extra = [c for c in recording.columns if c.startswith("task.")]
    cols = [*CSV_COLUMNS, *extra]
    idx = [recording.columns.index(c) for c in cols]
    names = [c.removeprefix("task.") for c in cols]
    ids = recording.primitive_ids
    prim = recording.columns.index("primitive")
    mu = recording.columns.index("mu")
    f = io.StringIO()
    f.write(",".join(names) + "\n")
    for row in recording.data:
        cells = []
        for i in idx:
            v = float(row[i])
            if i == prim and v.is_integer() and 0 <= v < len(ids):
                cells.append(ids[int(v)])
            elif i == mu and v.is_integer():
                cells.append(str(int(v)))
            else:
                cells.append(repr(v))
        f.write(",".join(cells) + "\n")
    write_whole(out, f.getvalue(), "CSV")  # a full disk leaves no torn CSV
    return len(recording.data)
