"""The recording's writer process, and the shared-memory ring the run fills for it.

The run's process copies each row into a preallocated ring of rows in shared memory and
publishes its count; this process (started by :class:`~tactile_dsl.recording.RecordingWriter`,
:func:`start_writer`) drains the ring into chunks
(:mod:`tactile_dsl.recording_codec`), so that the 1 kHz loop neither encodes nor makes a
system call for its recording.

Contracts:

- **Kill-safety.** A chunk is written as soon as ``flush_every`` rows are pending (the ring is
  looked at every :data:`POLL_S`), so that, while the writer keeps up, a SIGKILL of both
  processes loses fewer than ``flush_every`` rows and two poll periods' rows (50 + 4 of a 1 kHz
  robot: 54 ms; at a simulation's ten times real time, 50 + 40 rows). A writer held up (a
  disk slower than the rows) holds up to the ring's rows. The writer runs in a session of its
  own and ignores SIGINT, SIGTERM and SIGHUP: a Ctrl-C or a signal to the run's process group
  does not cut it short. When the run's process dies (its end of the wake pipe closes), the writer
  writes every row the run committed and exits: a SIGKILL of the run alone loses nothing.
- **Visibility.** During the run, a poll writes only rows counted at the previous poll (at
  least one poll period old), so that the rows' stores are visible whatever the CPU's memory
  order; at the end the pipe (a system call each side) orders everything before it.
- **Errors** (a full disk, the file removed) end the writer: it leaves the message and the
  rows kept (those of whole chunks on disk) in the ring's control block, which the run reads at
  its next row, and exits; nothing is written after the failure.

The ring (one shared mapping): a control block of int64 counters (:class:`Slot`), the last
error's message (UTF-8, :data:`MESSAGE_BYTES` at most), then ``rows`` × ``columns`` float64.
"""

from __future__ import annotations

import contextlib
import enum
import errno
import fcntl
import gc
import json
import mmap
import os
import select
import signal
import sys
import tempfile
import traceback
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from .recording_codec import ChunkCodec
from .writing import os_reason

__all__ = [
    "MESSAGE_BYTES",
    "POLL_S",
    "Ring",
    "Slot",
    "Status",
    "main",
    "serve",
    "start_writer",
    "write_all",
    "writer_argv",
]

POLL_S = 0.002  # [s] how often the writer looks at the ring
MESSAGE_BYTES = 1024
_MESSAGE_AT = 64  # [bytes] the message, after the control block
_ROWS_AT = 4096  # [bytes] the rows, page-aligned


class Slot(enum.IntEnum):
    """The control block's int64 counters."""

    COMMITTED = 0  # rows the run has put in the ring (monotonic; written by the run)
    WRITTEN = 1  # rows the writer has taken out and written (monotonic; by the writer)
    KEPT = 2  # rows in whole chunks on disk (by the writer)
    STATUS = 3  # a :class:`Status` (by the writer)
    MESSAGE_LEN = 4  # the error message's bytes (by the writer)
    READY = 5  # 1 once the writer serves the ring (its interpreter started, by the writer)


class Status(enum.IntEnum):
    RUNNING = 0
    FAILED = 1  # a write failed: the message says why
    DONE = 2  # every committed row written, the file closed


class Ring:
    """The shared ring of ``rows`` rows of ``columns``: a memfd's mapping (``fd``), which a
    writer started afresh maps too; or, where the file could not be given its size (a file
    size limit, ``ulimit -f``, binds a memfd too), an anonymous shared mapping (``fd`` None),
    which only a forked writer shares."""

    def __init__(self, rows: int, columns: int, fd: int | None = None) -> None:
        self.rows, self.columns, self.fd = rows, columns, fd
        size = self.size(rows, columns)
        if fd is None:
            self.map = mmap.mmap(-1, size)  # MAP_SHARED, zeroed
        else:
            self.map = mmap.mmap(fd, size, mmap.MAP_SHARED, mmap.PROT_READ | mmap.PROT_WRITE)
        self.ctl: npt.NDArray[np.int64] = np.frombuffer(self.map, np.int64, 8)
        self.data: npt.NDArray[np.float64] = np.frombuffer(
            self.map, np.float64, rows * columns, _ROWS_AT
        ).reshape(rows, columns)

    @staticmethod
    def size(rows: int, columns: int) -> int:
        """The mapping's bytes: the control block and message, then the float64 rows."""
        return _ROWS_AT + 8 * rows * columns

    @classmethod
    def create(cls, rows: int, columns: int) -> Ring:
        """A new zeroed ring: in a memfd where one can be made and sized, else anonymous."""
        size = cls.size(rows, columns)
        fd = None
        try:
            if hasattr(os, "memfd_create"):
                low = os.memfd_create("tskill-recording-ring", os.MFD_CLOEXEC)
            else:  # an unlinked file: the same sharing, where there is no memfd
                with tempfile.TemporaryFile() as f:
                    low = os.dup(f.fileno())
            fd = fcntl.fcntl(low, fcntl.F_DUPFD_CLOEXEC, 3)  # above the standard streams
            os.close(low)
            os.ftruncate(fd, size)
        except OSError:  # EFBIG under a file size limit, no memfd: the anonymous ring
            if fd is not None:
                os.close(fd)
            fd = None
        return cls(rows, columns, fd)

    def message(self) -> str:
        n = min(int(self.ctl[Slot.MESSAGE_LEN]), MESSAGE_BYTES)
        return bytes(self.map[_MESSAGE_AT : _MESSAGE_AT + n]).decode("utf-8", "replace")

    def fail(self, message: str) -> None:
        raw = message.encode("utf-8")[:MESSAGE_BYTES]
        self.map[_MESSAGE_AT : _MESSAGE_AT + len(raw)] = raw
        self.ctl[Slot.MESSAGE_LEN] = len(raw)
        self.ctl[Slot.STATUS] = Status.FAILED

    def take(self, start: int, n: int) -> npt.NDArray[np.float64]:
        """A copy of the ``n`` rows from row number ``start`` (counted from the first)."""
        i = start % self.rows
        if i + n <= self.rows:
            return self.data[i : i + n].copy()
        return np.concatenate((self.data[i:], self.data[: n - (self.rows - i)]))

    def close(self) -> None:
        """Unmap (the views into it are dropped first) and close its file."""
        del self.ctl, self.data
        with contextlib.suppress(BufferError, ValueError):
            self.map.close()
        if self.fd is not None:
            with contextlib.suppress(OSError):
                os.close(self.fd)
            self.fd = None


def writer_argv(spec: str) -> list[str]:
    """The command that starts a writer afresh on ``spec`` (the JSON :func:`main` reads)."""
    return [sys.executable, "-m", __name__, spec]


def start_writer(
    ring: Ring, out_fd: int, dtypes: Sequence[str], flush_every: int
) -> tuple[int, int]:
    """Start the writer process on ``ring`` and the file ``out_fd`` (its columns' storage
    types ``dtypes``): its process id and the write end of its wake pipe (a byte: close;
    closed with the run's process: its death).

    A ring in a memfd gets a fresh interpreter (``posix_spawn``, :func:`main`), which shares
    nothing else of the run's memory: the run's first writes to its pages after the start
    cost no copy-on-write. An anonymous ring gets a fork, which runs only :func:`serve`
    (numpy copies, zlib, ``os.write``: no lock another thread of the parent could hold) with
    every other descriptor closed, and ends with ``os._exit``. Either runs in a session of its
    own with /dev/null for its standard streams."""
    # the child's descriptors at 3 and above: it puts /dev/null on 0-2, and a run started with
    # its standard streams closed has its files there
    out_fd = fcntl.fcntl(out_fd, fcntl.F_DUPFD_CLOEXEC, 3)
    low_r, wake_w = os.pipe()
    wake_r = fcntl.fcntl(low_r, fcntl.F_DUPFD_CLOEXEC, 3)
    os.close(low_r)
    try:
        if ring.fd is not None:
            return _spawn(ring, ring.fd, out_fd, wake_r, dtypes, flush_every), wake_w
        return _fork(ring, out_fd, wake_r, wake_w, dtypes, flush_every), wake_w
    except BaseException:
        os.close(wake_w)
        raise
    finally:
        os.close(wake_r)
        os.close(out_fd)


_ONE_THREAD = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""The environment variables that keep numpy's BLAS to one thread in the spawned writer."""


def _spawn(
    ring: Ring, ring_fd: int, out_fd: int, wake_r: int, dtypes: Sequence[str], flush_every: int
) -> int:
    spec = {
        "ring_fd": ring_fd,
        "rows": ring.rows,
        "out_fd": out_fd,
        "wake_fd": wake_r,
        "dtypes": list(dtypes),
        "flush_every": flush_every,
    }
    argv = writer_argv(json.dumps(spec))
    null = [(os.POSIX_SPAWN_OPEN, fd, os.devnull, os.O_RDWR, 0) for fd in (0, 1, 2)]
    passed = (ring_fd, out_fd, wake_r)
    for fd in passed:
        os.set_inheritable(fd, True)
    # the writer does no linear algebra: no BLAS thread pool of its own (which would start on
    # every core at its numpy import, beside the loop); and it is a batch task, which does not
    # preempt the loop when it wakes to drain the ring
    env = {**os.environ, **{name: "1" for name in _ONE_THREAD}}
    try:
        try:
            pid = os.posix_spawn(argv[0], argv, env, file_actions=null, setsid=True)
        except NotImplementedError:  # no POSIX_SPAWN_SETSID here: a process group of its own
            pid = os.posix_spawn(argv[0], argv, env, file_actions=null, setpgroup=0)
    finally:
        for fd in passed:
            os.set_inheritable(fd, False)
    # (posix_spawn itself sets only SCHED_OTHER, FIFO or RR: the policy is set once it runs)
    with contextlib.suppress(AttributeError, OSError):  # no SCHED_BATCH here, or it has ended
        os.sched_setscheduler(pid, os.SCHED_BATCH, os.sched_param(0))
    return pid


def _fork(
    ring: Ring, out_fd: int, wake_r: int, wake_w: int, dtypes: Sequence[str], flush_every: int
) -> int:
    codec = ChunkCodec(dtypes)
    with warnings.catch_warnings():  # Python ≥ 3.12 warns of any fork with threads running
        warnings.simplefilter("ignore", DeprecationWarning)
        pid = os.fork()
    if pid == 0:  # the writer
        code = 0
        try:
            gc.disable()
            os.setsid()
            null = os.open(os.devnull, os.O_RDWR)
            for fd in (0, 1, 2):
                os.dup2(null, fd)
            lo, hi = sorted((out_fd, wake_r))
            for a, b in ((3, lo), (lo + 1, hi), (hi + 1, _max_fd())):  # wake_w among them
                if a < b:
                    os.closerange(a, b)
            _quiet()
            serve(ring, out_fd, wake_r, codec, flush_every)
        except BaseException as exc:  # a bug: reported as the recording's failure
            _report(ring, exc)
            code = 1
        finally:
            os._exit(code)
    return pid


def _quiet() -> None:
    """The writer's own settings: no signal from the run's terminal or group ends it (the run
    closes it, or its death does), and nothing of it may print (nor raise under -W error)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_IGN)
    warnings.simplefilter("ignore")


def _report(ring: Ring, exc: BaseException) -> None:
    with contextlib.suppress(BaseException):
        where = traceback.extract_tb(exc.__traceback__)[-1]
        ring.fail(f"its writer failed ({type(exc).__name__}: {exc}, line {where.lineno})")


def _max_fd() -> int:
    try:
        return min(os.sysconf("SC_OPEN_MAX"), 1 << 20)
    except (ValueError, OSError):
        return 1 << 16


def write_all(fd: int, data: bytes) -> None:
    """Write all of ``data`` to ``fd`` (a write may take part of it: a file size limit, a
    nearly full disk); raises ``OSError``."""
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        if n == 0:
            raise OSError(errno.EIO, "the file took no more bytes")
        view = view[n:]


def serve(ring: Ring, out_fd: int, wake_fd: int, codec: ChunkCodec, flush_every: int) -> None:
    """Drain ``ring`` into ``out_fd`` until the run closes the recording (a byte on
    ``wake_fd``) or dies (its end closed), then write what is left and return; on a failure,
    report it in the ring and return (the module docstring has the contracts)."""
    drained, seen, final = 0, 0, False
    ring.ctl[Slot.READY] = 1
    while True:
        ready, _, _ = select.select([wake_fd], [], [], POLL_S)
        if ready:
            with contextlib.suppress(OSError):
                os.read(wake_fd, 64)
            final = True  # a byte (the run closes) or end of file (the run's process is gone)
        committed = int(ring.ctl[Slot.COMMITTED])
        upto = committed if final else seen
        seen = committed
        while upto - drained >= flush_every or (final and upto > drained):
            # chunks of flush_every rows, several when behind (its start, a slow disk): a full
            # disk or a kill then keeps every whole chunk before it
            n = min(upto - drained, flush_every)
            chunk = codec.encode(ring.take(drained, n), drained)
            ring.ctl[Slot.WRITTEN] = drained + n  # its slots are free: the rows are copied
            try:
                write_all(out_fd, chunk)
                removed = os.fstat(out_fd).st_nlink == 0
            except OSError as exc:
                ring.fail(os_reason(exc))
                return
            if removed:  # nothing of it is left to read
                ring.ctl[Slot.KEPT] = 0
                ring.fail("the file was removed while the run wrote it (its directory deleted?)")
                return
            drained += n
            ring.ctl[Slot.KEPT] = drained
        if final:
            ring.ctl[Slot.STATUS] = Status.DONE
            return


def main(argv: list[str] | None = None) -> int:
    """The writer started afresh (:func:`writer_argv`): ``SPEC`` is the JSON of the ring's,
    the file's and the wake pipe's descriptors, the ring's rows, the columns' storage types
    and ``flush_every``."""
    _quiet()
    spec: dict[str, Any] = json.loads((sys.argv[1:] if argv is None else argv)[0])
    dtypes = spec["dtypes"]
    ring = Ring(spec["rows"], len(dtypes), spec["ring_fd"])
    try:
        serve(ring, spec["out_fd"], spec["wake_fd"], ChunkCodec(dtypes), spec["flush_every"])
    except BaseException as exc:  # a bug: reported as the recording's failure
        _report(ring, exc)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
