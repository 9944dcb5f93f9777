"""``tskill sweep``: a skill's success rate over variations and seeds, in parallel."""

from __future__ import annotations

import json
import time
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeRemainingColumn
from rich.table import Table

from tactile_dsl.errors import TskillError

from .errors import EXIT_FAILED, EXIT_INTERRUPTED, guarded
from .run import PlantChoice

if TYPE_CHECKING:
    from tactile_dsl.sweep import CellStats, RunRecord, RunSpec, SweepResult

__all__ = ["SweepProgress", "register", "require_option", "stats_table", "wide_console"]

LINE_EVERY_S = 10.0  # [s] between progress lines when not on a terminal

VaryOption = Annotated[
    list[str] | None,
    typer.Option(
        "--vary",
        metavar="KEY=SPEC",
        help="A key to vary (params.NAME, scene.NAME, plant.NAME) over a list (0,10,20), a "
        "range LOW:HIGH:N (N values, ends included) or a distribution uniform(LOW,HIGH) or "
        "normal(MEAN,STD) drawn --samples times (repeatable; the grid is the product).",
    ),
]
SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set", metavar="KEY=VALUE", help="An override every run takes (as tskill run --set)."
    ),
]
SeedsOption = Annotated[
    str,
    typer.Option(
        "--seeds",
        metavar="N|A-B",
        help="The plant's seeds each cell runs: N (1 to N) or A-B.",
    ),
]
SamplesOption = Annotated[
    int | None,
    typer.Option("--samples", help="How many times the distributions are drawn (cells)."),
]
SampleSeedOption = Annotated[
    int, typer.Option("--sample-seed", min=0, help="The seed of the distributions' draws.")
]
PlantOption = Annotated[
    PlantChoice,
    typer.Option(help="The simulated robot's imperfections (see tskill run --plant)."),
]
WorkersOption = Annotated[
    int | None,
    typer.Option("--workers", min=1, help="Worker processes on this machine (default: cores)."),
]
RayOption = Annotated[
    str | None,
    typer.Option(
        "--ray",
        metavar="ADDRESS",
        help="Run on the Ray cluster at ADDRESS (host:port, or auto) instead of local "
        "workers; needs pip install 'tskill[ray]'.",
    ),
]


def require_option(help_: str) -> Any:
    """``--require RATE``, a success rate in [0, 1]."""
    return typer.Option("--require", min=0.0, max=1.0, metavar="RATE", help=help_)


class SweepProgress:
    """The sweep's live bar on a terminal (done, running, success so far, time left); a line
    every :data:`LINE_EVERY_S` elsewhere. On stderr."""

    def __init__(self, console: Console, what: str = "runs") -> None:
        self.console = console
        self.what = what
        self.total = self.done = self.running = self.successes = self.failed = 0
        self._bar: Progress | None = None
        self._task: TaskID | None = None
        self._next = 0.0
        self._told = False

    def __enter__(self) -> SweepProgress:
        if self.console.is_terminal:
            self._bar = Progress(
                BarColumn(),
                TextColumn("{task.completed}/{task.total} {task.fields[what]}"),
                TextColumn("{task.fields[state]}"),
                TextColumn("left"),
                TimeRemainingColumn(),
                console=self.console,
                transient=True,
            )
            self._bar.__enter__()
            self._task = self._bar.add_task("", total=None, what=self.what, state="")
        self._next = time.monotonic() + LINE_EVERY_S
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._bar is not None:
            self._bar.__exit__(kind, exc, tb)

    def _state(self) -> str:
        ended = self.successes + self.failed
        share = f" ({100 * self.successes / ended:.0f} %)" if ended else ""
        return f"running {self.running}, succeeded {self.successes}/{ended}{share}"

    def _show(self, force: bool = False) -> None:
        if self._bar is not None and self._task is not None:
            self._bar.update(self._task, completed=self.done, total=self.total, state=self._state())
            return
        now = time.monotonic()
        if force or now >= self._next:
            self._next = now + LINE_EVERY_S
            self.console.print(f"{self.done}/{self.total} {self.what}, {self._state()}")

    def planned(self, total: int, held: int, held_successes: int) -> None:
        self.total += total
        self.done += held
        self.successes += held_successes
        self.failed += held - held_successes
        if held and self._bar is not None and self._task is not None:
            # the runs held are not made now: the time left is estimated from what is made
            self._bar.reset(self._task, total=self.total, completed=self.done)
        if held and not self._told:  # a tune plans each generation: said once
            self._told = True
            self.console.print(f"{held} of {total} {self.what} already in the directory: resumed")
        self._show(force=True)

    def started(self, spec: RunSpec) -> None:
        self.running += 1
        self._show()

    def finished(self, record: RunRecord) -> None:
        self.running -= 1
        self.done += 1
        if record.success:
            self.successes += 1
        else:
            self.failed += 1
        if record.status != "done":
            first = (record.error or "").strip().splitlines()
            self.console.print(
                f"run {record.run_id} (cell {record.cell}, seed {record.seed}) "
                f"{record.status}: {first[-1] if first else ''}"
            )
        self._show()


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


def _rate(s: CellStats) -> str:
    if s.rate is None:
        return "-"
    return f"{100 * s.rate:.0f} [{100 * s.low:.0f}-{100 * s.high:.0f}] %"


def _num(x: float | None, fmt: str = ".2f") -> str:
    return "-" if x is None else format(x, fmt)


def stats_table(title: str, keys: list[str], stats: list[CellStats]) -> Table:
    """The per-cell table of a sweep (or a tune's check); a key's column is headed by its name
    without its namespace. ``limits``: the runs in which the contact force went above its
    limit / τ was clipped / the torque rate was limited / a limit stopped the run."""
    table = Table(title=title, caption=_CAPTION)
    for k in keys:
        table.add_column(k.partition(".")[2] or k, justify="right")
    for col in ("ok/runs", "rate [95 %]", "peak F [N]", "P2 err", "limits", "≠truth", "failed"):
        table.add_column(col, justify="right")
    for s in stats:
        table.add_row(
            *(f"{s.values[k]:g}" for k in keys),
            f"{s.successes}/{s.runs}" + ("" if s.runs == s.planned else f" of {s.planned}"),
            _rate(s),
            f"{_num(s.peak_force_mean_n, '.1f')}/{_num(s.peak_force_max_n, '.1f')}",
            "-" if s.tracking_rms_percent is None else f"{s.tracking_rms_percent:.1f} %",
            f"{s.over_force_limit_runs}/{s.torque_clipped_runs}/"
            f"{s.torque_rate_clipped_runs}/{s.limit_stopped_runs}",
            str(s.truth_disagrees),
            f"{s.errors + s.crashed}" if s.errors + s.crashed else "",
        )
    return table


_CAPTION = (
    "peak F: the run's largest contact force, mean/max over the cell; P2 err: the force "
    "tracking's RMS error, % of f_d; limits: runs with F above its limit/τ clipped/τ rate "
    "limited/stopped by a limit; ≠truth: sensed verdict unlike the simulation's check; "
    "failed: runs that raised or crashed"
)


def wide_console() -> Console:
    """stdout; 120 columns wide when it is not a terminal (a log, a pipe)."""
    c = Console(highlight=False)
    if not c.is_terminal:
        c.width = 120
    return c


def _result_dict(r: SweepResult, require: float | None, met: bool) -> dict[str, object]:
    return {
        "sweep": r.plan.manifest(),
        "out": str(r.out),
        "executor": r.executor,
        "made": r.made,
        "held": r.held,
        "figure": str(r.figure),
        "require": require,
        "met": met,
        "cells": [s.to_dict() for s in r.stats],
    }


def interrupted_exit(out: Path, done: int, total: int) -> typer.Exit:
    typer.echo(
        f"\ntskill: interrupted with {done} of {total} runs kept in {out}/runs.jsonl; run the "
        "same command again (the same --out) to make the rest",
        err=True,
    )
    return typer.Exit(EXIT_INTERRUPTED)


def check_executor_options(workers: int | None, ray: str | None) -> None:
    if workers is not None and ray is not None:
        raise TskillError(
            "--workers sets this machine's worker processes; on a Ray cluster (--ray) each run "
            "is a task on the cluster's CPUs: give one or the other"
        )


@guarded
def sweep(
    file: Annotated[Path, typer.Argument(help="Skill file.", show_default=False)],
    vary: VaryOption = None,
    set_: SetOption = None,
    seeds: SeedsOption = "5",
    samples: SamplesOption = None,
    sample_seed: SampleSeedOption = 0,
    plant: PlantOption = PlantChoice.realistic,
    workers: WorkersOption = None,
    ray: RayOption = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="Sweep directory (default: sweeps/SKILL).")
    ] = None,
    keep_recordings: Annotated[
        bool,
        typer.Option(
            "--keep-recordings",
            help="Keep every run's directory (recording, plot) under OUT/recordings/ (tens "
            "of MB a run).",
        ),
    ] = False,
    require: Annotated[
        float | None, require_option("Exit 3 when any cell's success rate falls below RATE (0-1).")
    ] = None,
    json_: Annotated[
        bool, typer.Option("--json", help="Print the cells' statistics as JSON on stdout.")
    ] = False,
) -> None:
    """Run a skill over a grid (or draws) of θ, scene and plant values, each cell at several
    seeds, in parallel; print the success rate per cell with its Wilson 95 % interval, the
    force statistics and how often the limits acted; write OUT/runs.jsonl (one summary per run,
    streamed), OUT/runs.csv and OUT/sweep.png. Re-running with the same --out resumes. Exit 0,
    3 when --require is not met, 1 for invalid input, 130 interrupted."""
    from tactile_dsl.sweep import build_plan, open_executor, parse_seeds, parse_vary, run_sweep

    check_executor_options(workers, ray)
    if keep_recordings and ray is not None:
        raise TskillError(
            "--keep-recordings writes each run's directory on the machine that made it: on a "
            "Ray cluster they would be scattered over its nodes; keep recordings of a local sweep"
        )
    varies = [parse_vary(t) for t in vary or []]
    plan = build_plan(
        file,
        varies,
        parse_seeds(seeds),
        plant.value,
        fixed=set_ or [],
        samples=samples,
        sample_seed=sample_seed,
    )
    out_dir = out if out is not None else Path("sweeps") / file.stem
    if plant is PlantChoice.ideal and len(plan.seeds) > 1:
        typer.echo(
            "tskill: warning: the ideal plant draws nothing from the seed: every seed of a cell "
            "is the same run",
            err=True,
        )
    executor = open_executor(workers, ray)
    err = Console(highlight=False, stderr=True)
    total = len(plan.cells) * len(plan.seeds)
    err.print(
        f"sweep of {file}: {len(plan.cells)} cell(s) × {len(plan.seeds)} seed(s) = {total} "
        f"runs on {executor.describe()}, into {out_dir}/"
    )
    progress = SweepProgress(err)
    try:
        with progress:
            result = run_sweep(
                plan, executor, out_dir, keep_recordings=keep_recordings, listener=progress
            )
    except KeyboardInterrupt:
        raise interrupted_exit(out_dir, progress.done, total) from None
    finally:
        executor.close()
    # a cell without a finished run has no rate: it does not meet a requirement
    failing = [
        s for s in result.stats if require is not None and (s.rate is None or s.rate < require)
    ]
    if json_:
        typer.echo(json.dumps(_result_dict(result, require, not failing), indent=2))
    else:
        title = (
            f"{file} under the {plan.plant} plant, seeds {plan.seeds[0]}-{plan.seeds[-1]}: "
            f"{result.made} run(s) made, {result.held} resumed"
        )
        wide_console().print(stats_table(title, plan.keys, result.stats))
        err.print(f"runs: {out_dir}/runs.jsonl, {out_dir}/runs.csv; figure: {result.figure}")
    if failing:
        worst = min(failing, key=lambda s: s.rate or 0.0)
        at = ", ".join(f"{k}={v:g}" for k, v in worst.values.items()) or "the one cell"
        typer.echo(
            f"tskill: {len(failing)} cell(s) below --require {require:g}; the worst, {at}, "
            f"succeeded {worst.successes} of {worst.runs}",
            err=True,
        )
        raise typer.Exit(EXIT_FAILED)


def register(app: typer.Typer) -> None:
    app.command()(sweep)
