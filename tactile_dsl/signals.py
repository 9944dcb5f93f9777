"""Signals that end a run: SIGINT (Ctrl-C), SIGTERM (a service manager, ``kill``) and SIGHUP
(the terminal closed) all take the same clean stop.

Python turns SIGINT into :class:`KeyboardInterrupt`; :func:`stop_on_termination` makes SIGTERM
and SIGHUP raise :class:`Interrupted`, a KeyboardInterrupt that names its signal, so that every
place that ends a run cleanly on Ctrl-C (the loop stops the robot, closes the recording, writes
the summary) does so for all three. A :class:`SignalShield` holds the signals back while that
clean stop runs: a second Ctrl-C during it is acted on once the summary is written, not half-way
through writing it.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType

__all__ = [
    "STOP_SIGNALS",
    "Interrupted",
    "SignalShield",
    "signal_name",
    "stop_on_termination",
]

STOP_SIGNALS = tuple(
    s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None
)


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal other than SIGINT; ``signal_name`` is its name (``SIGTERM``)."""

    def __init__(self, signal_name: str) -> None:
        super().__init__(signal_name)
        self.signal_name = signal_name


def signal_name(exc: KeyboardInterrupt) -> str:
    """The signal behind a KeyboardInterrupt: an :class:`Interrupted`'s, else SIGINT."""
    return exc.signal_name if isinstance(exc, Interrupted) else "SIGINT"


def _raise(signum: int, frame: FrameType | None) -> None:
    raise Interrupted(signal.Signals(signum).name)


def stop_on_termination() -> None:
    """Make SIGTERM and SIGHUP raise :class:`Interrupted` in the main thread, unless the process
    was started ignoring them (no-op elsewhere: only the main thread may set handlers)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for s in STOP_SIGNALS:
        # a signal the process was started ignoring (nohup: SIGHUP) stays ignored
        if s != signal.SIGINT and signal.getsignal(s) is not signal.SIG_IGN:
            signal.signal(s, _raise)


class SignalShield:
    """Holds SIGINT, SIGTERM and SIGHUP back from :meth:`hold` to :meth:`release`; one that came
    meanwhile is delivered again at the release, to the handler it was held back from. Outside
    the main thread (where handlers cannot be set) it does nothing."""

    def __init__(self) -> None:
        self._pending: list[int] = []
        self._previous: dict[int, object] | None = None

    def hold(self) -> None:
        if self._previous is not None or threading.current_thread() is not threading.main_thread():
            return
        self._previous = {s: signal.getsignal(s) for s in STOP_SIGNALS}
        for s in STOP_SIGNALS:
            signal.signal(s, self._collect)

    def _collect(self, signum: int, frame: FrameType | None) -> None:
        self._pending.append(signum)

    def release(self) -> None:
        previous, self._previous = self._previous, None
        if previous is None:
            return
        for s, handler in previous.items():
            signal.signal(s, handler)  # type: ignore[arg-type]
        if self._pending:
            first = self._pending[0]
            self._pending.clear()
            signal.raise_signal(first)
