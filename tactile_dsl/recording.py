"""The run recording: every control step, streamed to disk so that nothing is lost.

Format (``recording.tsrec``): one line of JSON (the header: columns, units, the skill, the task
frame, primitive ids), then rows of little-endian float64, one per control step, appended in
chunks and flushed at least every ``flush_every`` steps (100 ms of a 1 kHz run). A process killed
mid-run leaves a file whose complete rows all read back; a torn last row is ignored.

Poses, twists and wrenches are in the task frame (the skill's frame), quaternions (w, x, y, z).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, NoReturn

import numpy as np

from .compiled import FloatArray
from .errors import TskillError
from .writing import os_reason

__all__ = [
    "BASE_COLUMNS",
    "CSV_COLUMNS",
    "Recording",
    "RecordingWriteError",
    "RecordingWriter",
    "read_recording",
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


@dataclass(frozen=True)
class Recording:
    path: Path
    header: dict[str, Any]
    data: FloatArray  # (rows, columns)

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


def resolve_recording_path(run: str | Path) -> Path:
    p = Path(run)
    if p.is_dir():
        p = p / RECORDING_NAME
    if not p.exists():
        raise TskillError(
            f"{run}: no recording there (expected {RECORDING_NAME} in a run directory)"
        )
    return p


def read_recording(run: str | Path) -> Recording:
    """Read a recording (a run directory or the file), up to its last complete row."""
    path = resolve_recording_path(run)
    raw = path.read_bytes()
    end = raw.find(b"\n")
    if end < 0:
        raise TskillError(f"{path}: not a tskill recording (no header)")
    try:
        header = json.loads(raw[:end])
    except json.JSONDecodeError:
        raise TskillError(f"{path}: not a tskill recording (bad header)") from None
    if header.get("format") != FORMAT:
        raise TskillError(f"{path}: unknown recording format {header.get('format')!r}")
    ncol = len(header["columns"])
    body = raw[end + 1 :]
    rows = len(body) // (8 * ncol)
    data = np.frombuffer(body[: rows * 8 * ncol], dtype="<f8").reshape(rows, ncol)
    return Recording(path, header, data.astype(np.float64))


def write_csv(recording: Recording, out: Path) -> int:
    """The CSV of ``tskill export``: :data:`CSV_COLUMNS` plus the task-state columns."""
    extra = [c for c in recording.columns if c.startswith("task.")]
    cols = [*CSV_COLUMNS, *extra]
    idx = [recording.columns.index(c) for c in cols]
    names = [c.removeprefix("task.") for c in cols]
    ids = recording.primitive_ids
    with open(out, "w", encoding="utf-8", newline="") as f:
        f.write(",".join(names) + "\n")
        prim = recording.columns.index("primitive")
        for row in recording.data:
            cells = []
            for c, i in zip(cols, idx, strict=True):
                if i == prim and ids:
                    cells.append(ids[int(row[i])])
                elif c in ("mu",):
                    cells.append(str(int(row[i])))
                else:
                    cells.append(repr(float(row[i])))
            f.write(",".join(cells) + "\n")
    return len(recording.data)
