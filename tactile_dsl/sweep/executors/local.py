"""Worker processes on this machine: a pool of its own rather than ``concurrent.futures``, whose
pool is broken for good by one worker's death.

Each worker is a spawned process (no fork of a parent that may hold threads) that runs one
:class:`~tactile_dsl.sweep.plan.RunSpec` at a time, sent and answered over its own pipe. The
parent waits on every busy worker's pipe and its process sentinel at once: a record arrives, or
the process is gone, in which case its run is reported ``crashed`` (with the exit code or the
signal) and a new worker takes its place.

The workers are kept from one :meth:`LocalPool.run` to the next (a tune's generations) until
:meth:`LocalPool.close`. They start ignoring SIGINT and sit in a process group of their own, so
that a Ctrl-C at the terminal reaches the sweep alone, which then stops them; and each watches
its parent, exiting when the parent is gone (a sweep killed with SIGKILL leaves no orphans
running on).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess

from ...errors import TskillError
from ..plan import RunSpec
from ..record import RunRecord
from .base import Executor, OnDone, OnStart, crashed_record

__all__ = ["LocalPool"]

RunFunction = Callable[[RunSpec], RunRecord]
PARENT_POLL_S = 1.0  # [s] how often a worker checks that its parent lives
STOP_GRACE_S = 2.0  # [s] a stopped worker's time to exit before it is killed


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(PARENT_POLL_S)
        if os.getppid() != parent:
            os._exit(1)


def _worker_main(conn: Connection, parent: int, run: RunFunction | None) -> None:
    """A worker's life: runs in, records out, until told to stop or the pipe closes."""
    os.setpgrp()  # the terminal's Ctrl-C goes to the sweep, which stops its workers
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    if run is None:
        from ..worker import execute  # loads MuJoCo and pinocchio once per worker

        run = execute
    while True:
        try:
            spec = conn.recv()
        except (EOFError, OSError):
            return
        if spec is None:
            return
        conn.send(run(spec))


@dataclass
class _Worker:
    process: BaseProcess
    conn: Connection
    spec: RunSpec | None = None
    started: float = 0.0

    @property
    def label(self) -> str:
        return f"local:{self.process.pid}"


def _exit_text(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with code {code}"


class LocalPool(Executor):
    """``workers`` worker processes on this machine, each making runs with ``run`` (a
    module-level function, which a spawned process imports; default:
    :func:`~tactile_dsl.sweep.worker.execute`)."""

    name = "local"

    def __init__(self, workers: int, run: RunFunction | None = None) -> None:
        if workers < 1:
            raise TskillError(f"--workers {workers}: at least one worker")
        self._n = workers
        self._run = run
        self._pool: list[_Worker] = []  # kept between run() calls (a tune's generations)
        self._ctx = mp.get_context("spawn")

    @property
    def workers(self) -> int:
        return self._n

    def describe(self) -> str:
        return f"{self._n} worker process(es) on this machine"

    def _start(self) -> _Worker:
        parent_end, child_end = self._ctx.Pipe()
        p = self._ctx.Process(
            target=_worker_main,
            args=(child_end, os.getpid(), self._run),
            name="tskill-sweep",
            daemon=True,
        )
        # the child starts ignoring SIGINT (an ignored signal stays ignored across exec): a
        # Ctrl-C while it imports reaches the sweep alone, not a child without its handler yet
        held = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            p.start()
        finally:
            signal.signal(signal.SIGINT, held)
        child_end.close()
        return _Worker(p, parent_end)

    def run(self, specs: Sequence[RunSpec], on_start: OnStart, on_done: OnDone) -> None:
        todo = deque(specs)
        if not todo:
            return
        pool = self._pool
        while len(pool) < min(self._n, len(todo)):
            pool.append(self._start())
        try:
            while todo or any(w.spec is not None for w in pool):
                for i, w in enumerate(pool):
                    if w.spec is not None or not todo:
                        continue
                    if not w.process.is_alive():  # died between runs
                        w.conn.close()
                        pool[i] = w = self._start()
                    spec = todo.popleft()
                    try:
                        w.conn.send(spec)
                    except OSError:  # it died as the run was sent: a new worker takes it
                        todo.appendleft(spec)
                        w.conn.close()
                        pool[i] = self._start()
                        continue
                    w.spec, w.started = spec, time.monotonic()
                    on_start(spec)
                busy = [w for w in pool if w.spec is not None]
                ready = set(wait([x for w in busy for x in (w.conn, w.process.sentinel)]))
                for i, w in enumerate(pool):
                    if w.spec is None:
                        continue
                    if w.conn in ready:
                        try:
                            rec = w.conn.recv()
                        except (EOFError, OSError):
                            rec = None
                        if rec is not None:
                            w.spec = None
                            on_done(rec)
                            continue
                    if w.conn in ready or w.process.sentinel in ready:
                        w.process.join(STOP_GRACE_S)
                        spec, w.spec = w.spec, None
                        why = f"its worker process {_exit_text(w.process.exitcode)}"
                        on_done(crashed_record(spec, why, time.monotonic() - w.started, w.label))
                        w.conn.close()
                        pool[i] = self._start()
        except BaseException:
            self.close()  # interrupted (or a callback failed): the runs under way are abandoned
            raise

    def close(self) -> None:
        """Stop every worker: an idle one is asked to exit, a busy one (its run abandoned) is
        terminated; any left after :data:`STOP_GRACE_S` is killed."""
        pool, self._pool = self._pool, []
        for w in pool:
            try:
                if w.spec is None and w.process.is_alive():
                    w.conn.send(None)  # idle: a clean exit
                else:
                    w.process.terminate()  # busy: its run is abandoned
            except (OSError, ValueError):
                pass
        deadline = time.monotonic() + STOP_GRACE_S
        for w in pool:
            w.process.join(max(0.0, deadline - time.monotonic()))
            if w.process.is_alive():
                w.process.kill()
                w.process.join()
            w.conn.close()
