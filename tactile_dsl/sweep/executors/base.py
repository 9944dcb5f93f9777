"""The executor contract: runs in, records out, as they finish.

An :class:`Executor` makes every run of a list of :class:`~tactile_dsl.sweep.plan.RunSpec`
(in any order, as many at a time as it has workers) and reports each as it starts and as it
ends; a run whose worker dies is reported ``crashed`` and the executor goes on with a new
worker. Interrupted (KeyboardInterrupt in the caller), it stops its workers, abandons the runs
under way (they are not reported) and re-raises.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence

from ..plan import RunSpec
from ..record import RunRecord

__all__ = ["Executor", "OnDone", "OnStart", "crashed_record"]

OnStart = Callable[[RunSpec], None]
OnDone = Callable[[RunRecord], None]


class Executor(ABC):
    """Where a sweep's runs are made."""

    name: str = ""

    @property
    @abstractmethod
    def workers(self) -> int:
        """How many runs it makes at a time."""

    @abstractmethod
    def describe(self) -> str:
        """One line for the user: where the runs go."""

    @abstractmethod
    def run(self, specs: Sequence[RunSpec], on_start: OnStart, on_done: OnDone) -> None:
        """Make every run of ``specs``; call ``on_start`` as each starts and ``on_done`` with
        its record as it ends (in the caller's thread)."""

    def close(self) -> None:  # noqa: B027 (most executors hold nothing between sweeps)
        """Let go of what it holds (a cluster connection)."""


def crashed_record(spec: RunSpec, why: str, elapsed_s: float, worker: str) -> RunRecord:
    """The record of a run whose worker died."""
    return RunRecord(
        run_id=spec.run_id,
        cell=spec.cell,
        seed=spec.seed,
        values=dict(spec.values),
        status="crashed",
        overrides=list(spec.overrides),
        error=why,
        elapsed_s=round(elapsed_s, 3),
        worker=worker,
    )
