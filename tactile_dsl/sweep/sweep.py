"""A sweep from plan to table: the runs the directory does not hold yet are made by the
executor, each record is kept as it arrives, and the cells' statistics and the figure follow.

:func:`make_runs` is the part ``tskill tune`` shares: runs in, records kept in the store, the
ones the store already holds not made again.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from .executors.base import Executor
from .figure import plot_sweep
from .plan import RunSpec, SweepPlan
from .record import RunRecord
from .stats import CellStats, cell_stats
from .store import SweepStore

__all__ = ["SweepListener", "SweepResult", "make_runs", "run_sweep"]

FIGURE = "sweep.png"
RECORDINGS = "recordings"


class SweepListener(Protocol):
    """What follows a sweep as it goes (the command line's progress bar)."""

    def planned(self, total: int, held: int, held_successes: int) -> None:
        """``total`` runs in the plan, ``held`` of them in the directory already, of which
        ``held_successes`` succeeded."""

    def started(self, spec: RunSpec) -> None: ...

    def finished(self, record: RunRecord) -> None: ...


class _Quiet:
    def planned(self, total: int, held: int, held_successes: int) -> None:
        pass

    def started(self, spec: RunSpec) -> None:
        pass

    def finished(self, record: RunRecord) -> None:
        pass


@dataclass(frozen=True)
class SweepResult:
    """A finished sweep: its plan, directory, per-cell statistics, the records of its runs (in
    the plan's order), how many runs this invocation made and how many the directory held,
    where the runs were made, and the figure."""

    plan: SweepPlan
    out: Path
    stats: list[CellStats]
    records: list[RunRecord]
    made: int
    held: int
    executor: str
    figure: Path


def make_runs(
    specs: Sequence[RunSpec],
    executor: Executor,
    store: SweepStore,
    listener: SweepListener | None = None,
) -> int:
    """Make the runs of ``specs`` that ``store`` does not hold (each once), keeping each
    record as it ends; returns how many were made."""
    listener = listener or _Quiet()
    unique = {s.run_id: s for s in specs}  # a tune may ask for one θ twice: one run
    todo = [s for s in unique.values() if not store.done(s.run_id)]
    held = [store.records[i] for i in unique if store.done(i)]
    listener.planned(len(unique), len(held), sum(r.success for r in held))

    def done(rec: RunRecord) -> None:
        store.add(rec)
        listener.finished(rec)

    executor.run(todo, listener.started, done)
    return len(todo)


def run_sweep(
    plan: SweepPlan,
    executor: Executor,
    out: Path,
    *,
    keep_recordings: bool = False,
    listener: SweepListener | None = None,
) -> SweepResult:
    """Run ``plan`` into ``out`` (resuming what it holds); the CSV is written even when the
    sweep is interrupted (KeyboardInterrupt, re-raised)."""
    store = SweepStore(out, plan.manifest(), plan.keys).open()
    specs = plan.runs((out / RECORDINGS).resolve() if keep_recordings else None)
    held = sum(store.done(s.run_id) for s in specs)

    def ours() -> list[RunRecord]:
        # a record keeps the cell index of the sweep that made it: a resumed sweep's grid may
        # number its cells otherwise (a value added, the keys in another order)
        return [
            dataclasses.replace(store.records[s.run_id], cell=s.cell)
            for s in specs
            if s.run_id in store.records
        ]

    try:
        made = make_runs(specs, executor, store, listener)
    finally:
        store.write_table(ours())
        store.close()
    records = ours()
    stats = cell_stats(plan.cells, len(plan.seeds), records)
    figure = plot_sweep(plan, stats, records, out / FIGURE)
    return SweepResult(plan, out, stats, records, made, held, executor.describe(), figure)
