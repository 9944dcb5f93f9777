"""A run's progress while it goes: on a terminal a live bar of simulated time against the
skill's timeout (with the time left at the current pace), the active primitive, μ, the contact
force and the task metric; elsewhere (a pipe, CI) one line every :data:`LINE_EVERY_S` seconds.
Both on stderr, so that ``--json`` output stays clean."""

from __future__ import annotations

import math
import time
from types import TracebackType
from typing import TYPE_CHECKING

from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

if TYPE_CHECKING:
    from tactile_dsl.run import Progress as RunProgress

__all__ = ["LINE_EVERY_S", "LiveProgress"]

LINE_EVERY_S = 5.0  # [s] of wall time between lines when not on a terminal


def _describe(p: RunProgress) -> str:
    text = f"{p.kind} {p.primitive}  μ {p.mu}  {p.force_n:6.2f} N"
    if math.isnan(p.target):  # no success criterion: no metric to show against it
        return text
    return f"{text}  {p.metric:.3g} / {p.target:g} {p.unit}"


class LiveProgress:
    """``with LiveProgress(console) as live: run_skill(..., progress=live.update)``."""

    def __init__(self, console: Console) -> None:
        self.console = console
        self.terminal = console.is_terminal
        self._bar: Progress | None = None
        self._task: TaskID | None = None
        self._next_line = 0.0

    def __enter__(self) -> LiveProgress:
        if self.terminal:
            self._bar = Progress(
                TextColumn("{task.fields[sim]}"),
                BarColumn(),
                TimeElapsedColumn(),
                TextColumn("left ≤"),
                TimeRemainingColumn(),
                TextColumn("{task.description}"),
                console=self.console,
                transient=True,
                refresh_per_second=8,
            )
            self._bar.__enter__()
            self._task = self._bar.add_task("starting", total=None, sim="")
        self._next_line = time.monotonic() + LINE_EVERY_S
        return self

    def update(self, p: RunProgress) -> None:
        """Called by the loop every few cycles: cheap (a lock and a few fields)."""
        if self._bar is not None and self._task is not None:
            self._bar.update(
                self._task,
                completed=p.t,
                total=p.timeout_s,
                description=_describe(p),
                sim=f"{p.t:7.2f} / {p.timeout_s:g} s",
            )
            return
        now = time.monotonic()
        if now >= self._next_line:
            self._next_line = now + LINE_EVERY_S
            self.console.print(f"t = {p.t:7.2f} / {p.timeout_s:g} s  {_describe(p)}")

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._bar is not None:
            self._bar.__exit__(kind, exc, tb)
