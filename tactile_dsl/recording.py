"""The run recording: every control step, streamed to disk so that nothing is lost.

Format 2 (``recording.tsrec``): one line of JSON (the header: columns, units, each column's
storage type, the skill, the task frame, primitive ids), then chunks of rows, one row per
control step (:mod:`tactile_dsl.recording_codec`: what ``tskill export`` writes exact, the rest
in float32, a third of float64's size in all), written by a process of their own
(:mod:`tactile_dsl.recording_writer`) at least every :data:`FLUSH_EVERY` rows. A run killed
mid-run leaves a file whose complete chunks all read back; format 1 (float64 rows, no chunks)
still reads. The reader, which checks a file's header and rows and reads around what is
damaged, is :mod:`tactile_dsl.recording_reader`.

Poses, twists and wrenches are in the task frame (the skill's frame), quaternions (w, x, y, z).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from . import recording_writer
from .compiled import FloatArray
from .errors import TskillError
from .recording_writer import Ring, Slot, Status, start_writer
from .writing import os_reason, write_whole

__all__ = [
    "BASE_COLUMNS",
    "CSV_COLUMNS",
    "FORMAT",
    "FORMATS",
    "RECORDING_NAME",
    "Damage",
    "Recording",
    "RecordingWriteError",
    "RecordingWriter",
    "column_storage",
    "write_csv",
]

FORMAT = "tskill-recording/2"
FORMATS = ("tskill-recording/1", FORMAT)  # what the reader reads: 1 is float64 rows, unchunked
RECORDING_NAME = "recording.tsrec"
FLUSH_EVERY = 50  # [rows] a chunk: 50 ms of a 1 kHz run
RING_ROWS = 16384  # [rows] the ring: 16 s of a 1 kHz run
CHECK_EVERY = 1024  # [rows] how often a commit looks at the writer (alive, room)
STALL_S = 5.0  # [s] how long a commit waits for room in a full ring
CLOSE_TIMEOUT_S = 60.0  # [s] how long close waits for the writer to finish
READY_TIMEOUT_S = 2.0  # [s] how long a run waits for its writer to start serving the ring
_UNSEEN = -1  # the writer's wait status when another hand reaped it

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


def column_storage(name: str) -> str:
    """A column's storage type: ``f8`` (exact) for what ``tskill export`` writes (and teaching
    reads), ``f4`` for the rest (twists, torques, the desired pose and moments)."""
    return "f8" if name in CSV_COLUMNS or name.startswith("task.") else "f4"


class RecordingWriter:
    """Streams rows to a recording: ``row`` is a preallocated buffer the caller fills, then
    ``commit``s; a writer process (:mod:`tactile_dsl.recording_writer`, whose docstring has the
    kill-safety) encodes and writes them.

    The header is written here, before the writer starts: a file that cannot be created or take
    its header raises :class:`RecordingWriteError` at once. A later failure (a full disk, the
    file removed) is raised by the first ``commit`` after the writer reports it, or by
    ``close``; once only, and nothing is written after it. :attr:`rows_kept` is then the
    complete rows on disk (valid once closed). ``commit`` copies the row into the shared ring
    and publishes its count; when the ring is full (the writer ``ring_rows`` rows behind: a
    stalled disk) it waits for room, at most :data:`STALL_S`, and then fails.
    """

    def __init__(
        self,
        path: Path,
        header: dict[str, Any],
        columns: Sequence[str],
        flush_every: int = FLUSH_EVERY,
        ring_rows: int = RING_ROWS,
    ) -> None:
        every = max(min(CHECK_EVERY, ring_rows // 2), 1)  # rows between looks at the writer
        if not 1 <= flush_every <= ring_rows - every:
            raise ValueError(  # the writer would wait for rows the full ring cannot hold
                f"flush_every must be 1..{ring_rows - every} for a ring of {ring_rows} rows, "
                f"not {flush_every}"
            )
        self.path = path
        self.columns = tuple(columns)
        self.row = np.zeros(len(self.columns))
        self.rows_kept = 0  # complete rows on disk, once closed
        self.error: RecordingWriteError | None = None
        storage = [column_storage(c) for c in self.columns]
        head = {
            "format": FORMAT,
            "columns": list(self.columns),
            "units": {c: UNITS.get(c, "") for c in self.columns},
            "storage": storage,
            **header,
        }
        line = json.dumps(head).encode("utf-8") + b"\n"
        try:
            f = open(path, "wb", buffering=0)  # noqa: SIM115 (handed to the writer below)
        except OSError as exc:
            raise RecordingWriteError(path, os_reason(exc)) from None
        with f:  # the writer has its own descriptor of it
            try:
                recording_writer.write_all(f.fileno(), line)  # looked up: a test's fault seam
            except OSError as exc:
                raise RecordingWriteError(path, os_reason(exc)) from None
            ring = Ring.create(ring_rows, len(self.columns))
            try:
                self._pid, wake_w = start_writer(ring, f.fileno(), storage, flush_every)
            except OSError as exc:  # no process to be had (a process limit, no memory)
                ring.close()
                raise RecordingWriteError(
                    path, f"cannot start its writer: {os_reason(exc)}"
                ) from None
        self._exit: int | None = None  # the writer's wait status, once it has ended
        self._ring, self._wake = ring, wake_w
        self._ctl, self._rows, self._cap = ring.ctl, ring.data, ring_rows
        self._n = 0  # rows committed
        self._slot = 0  # the ring slot of the next row
        self._every = every
        self._check_at = every  # the next commit that looks at the writer
        self._failed = False
        self._closed = False
        self._done = False  # failed or closed: commits write nothing

    @property
    def rows_committed(self) -> int:
        return self._n

    @property
    def rows_written(self) -> int:
        """Rows the writer has taken out of the ring and written (or is writing)."""
        return int(self._ctl[Slot.WRITTEN]) if not self._closed else self._written_at_close

    @property
    def pid(self) -> int:
        """The writer process's id."""
        return self._pid

    def _ended(self) -> bool:
        """Whether the writer has ended (reaped here, once)."""
        if self._exit is None:
            try:
                pid, status = os.waitpid(self._pid, os.WNOHANG)
            except ChildProcessError:  # reaped elsewhere (SIGCHLD ignored): its status unknown
                pid, status = self._pid, _UNSEEN
            if pid == 0:
                return False
            self._exit = status
        return True

    def _exit_reason(self) -> str:
        status = self._exit
        if status is None:
            return f"it did not finish within {CLOSE_TIMEOUT_S:g} s"
        if status == _UNSEEN:
            return "its exit status was not seen: SIGCHLD ignored?"
        if os.WIFSIGNALED(status):
            return f"killed by {signal.Signals(os.WTERMSIG(status)).name}"
        return f"exit status {os.waitstatus_to_exitcode(status)}"

    def commit(self) -> None:
        """Append ``row``; raises :class:`RecordingWriteError` (see the class)."""
        if self._done:
            if self._closed:
                raise ValueError(f"{self.path}: a row committed after the recording was closed")
            return
        n = self._n
        if n >= self._check_at:
            self._check_writer()
        self._rows[self._slot] = self.row
        n += 1
        self._n = n
        self._ctl[0] = n  # Slot.COMMITTED, published after the row
        self._slot = self._slot + 1 if self._slot + 1 < self._cap else 0
        if self._ctl[3]:  # Slot.STATUS: the writer has failed
            self._raise_reported()

    def wait_ready(self, timeout_s: float = READY_TIMEOUT_S) -> bool:
        """Wait until the writer serves the ring (True) or ``timeout_s`` has passed (False;
        rows wait in the ring meanwhile); raises :class:`RecordingWriteError` when the writer
        has failed or ended first. A run calls it before its first cycle, so that such a
        writer stops the run before the robot moves, and so that a writer started afresh is
        done starting its interpreter (CPU-bound work that would compete with the first
        cycles; measurements in docs/notes/startup.md)."""
        deadline = time.monotonic() + timeout_s
        while not self._ctl[Slot.READY]:
            if self._ctl[Slot.STATUS] == Status.FAILED:
                self._raise_reported()
            if self._ended():
                self._fail(f"its writer process ended unexpectedly ({self._exit_reason()})")
            if time.monotonic() > deadline:
                return False
            time.sleep(0.002)
        return True

    def _check_writer(self) -> None:
        """Every ``_every`` rows: the writer still alive, and room for the next ``_every``."""
        if self._ended() and self._ctl[Slot.STATUS] != Status.FAILED:
            self._fail(f"its writer process ended unexpectedly ({self._exit_reason()})")
        deadline = None
        while self._n - int(self._ctl[Slot.WRITTEN]) > self._cap - self._every:
            if self._ctl[Slot.STATUS] == Status.FAILED:
                self._raise_reported()
            if self._ended():
                self._fail(f"its writer process ended unexpectedly ({self._exit_reason()})")
            now = time.monotonic()
            deadline = deadline or now + STALL_S
            if now > deadline:
                self._fail(f"its writer fell {self._cap} rows behind for {STALL_S:g} s")
            time.sleep(0.001)
        self._check_at = self._n + self._every

    def _raise_reported(self) -> NoReturn:
        self._fail(self._ring.message())

    def _fail(self, reason: str) -> NoReturn:
        self._failed = self._done = True
        self.error = RecordingWriteError(self.path, reason)
        raise self.error

    def close(self) -> None:
        """Have the writer write what is left, wait for it and close (idempotent); raises
        :class:`RecordingWriteError` when the last rows cannot be written (the file is closed
        either way) and the failure was not raised before."""
        if self._closed:
            return
        self._closed = self._done = True
        with contextlib.suppress(OSError):
            os.write(self._wake, b"x")  # the end: write what is left
        deadline = time.monotonic() + CLOSE_TIMEOUT_S
        while not self._ended():
            if time.monotonic() > deadline:  # a disk that hangs: the rows on it are kept
                with contextlib.suppress(OSError):
                    os.kill(self._pid, signal.SIGKILL)
                for _ in range(5000):  # a process in a hung write may not die at once
                    if self._ended():
                        break
                    time.sleep(0.001)
                self._exit = None  # its reason: it did not finish in time
                break
            time.sleep(0.001)
        with contextlib.suppress(OSError):
            os.close(self._wake)
        status = int(self._ctl[Slot.STATUS])
        self.rows_kept = int(self._ctl[Slot.KEPT])
        self._written_at_close = int(self._ctl[Slot.WRITTEN])
        message = self._ring.message()
        del self._ctl, self._rows
        self._ring.close()
        if self._failed:
            return
        if status == Status.FAILED:
            self._fail(message)
        if status != Status.DONE:
            self._fail(f"its writer process ended unexpectedly ({self._exit_reason()})")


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
