"""``tskill compare``: two runs side by side (e.g. the framework and ``--baseline impedance``)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from tactile_dsl.errors import TskillError

from .errors import guarded, warn

if TYPE_CHECKING:  # the comparison reads summaries through the run package (it loads MuJoCo)
    from tactile_dsl.compare import Comparison, RunFigures

__all__ = ["register"]


def _result(f: RunFigures) -> str:
    if f.success is None:
        return f"not measured: {escape(f.reason)}"
    return "[green]success[/green]" if f.success else f"[red]failed[/red]: {escape(f.reason)}"


def _metric(f: RunFigures) -> str:
    if f.metric is None or math.isnan(f.metric_value):
        return "–"
    return f"{f.metric} = {f.metric_value:.4g} {f.metric_unit}".rstrip()


def _cv(f: RunFigures) -> str:
    return "–" if math.isnan(f.force_cv) else f"{100.0 * f.force_cv:.1f} %"


def _tracking(f: RunFigures) -> str:
    if math.isnan(f.tracking_rms_percent):
        return "–"
    return f"{f.tracking_rms_percent:.1f} % RMS (mean {f.tracking_error_mean_n:+.2f} N)"


def _true_tracking(f: RunFigures) -> str:
    if math.isnan(f.true_tracking_rms_percent):
        return "–"
    return f"{f.true_tracking_rms_percent:.1f} % RMS (mean {f.true_tracking_error_mean_n:+.2f} N)"


def comparison_table(comp: Comparison) -> Table:
    """The comparison as one table: a row per figure, a column per run."""
    a, b = comp.figures
    skills = a.skill if a.skill == b.skill else f"{a.skill} / {b.skill}"
    table = Table(
        title=f"{skills}: {escape(comp.a.label)} against {escape(comp.b.label)}",
        caption=f"A: {escape(a.run)}\nB: {escape(b.run)}",
    )
    table.add_column("")
    table.add_column(f"A: {escape(comp.a.path.name or a.run)}", overflow="fold")
    table.add_column(f"B: {escape(comp.b.path.name or b.run)}", overflow="fold")
    rows = (
        ("skill", lambda f: f.skill),
        ("control", lambda f: f.control),
        ("result", _result),
        ("outcome", lambda f: ", ".join(f"{k} = {v:.4g}" for k, v in f.outcome.items())),
        ("success metric", _metric),
        ("P2 contact force mean", lambda f: f"{f.force_mean_n:.2f} N"),
        ("P2 contact force spread (std)", lambda f: f"{f.force_std_n:.2f} N"),
        ("P2 coefficient of variation", _cv),
        ("P2 force tracking error", _tracking),
        ("P2 true force tracking error", _true_tracking),
        ("peak contact force", lambda f: f"{f.force_max_n:.2f} N"),
        ("contact losses", lambda f: str(f.contact_losses)),
        ("recoveries", lambda f: str(f.recoveries)),
        ("time simulated", lambda f: f"{f.sim_time_s:.1f} s"),
    )
    for name, show in rows:
        table.add_row(name, show(a), show(b))
    return table


@guarded
def compare(
    run_a: Annotated[
        Path, typer.Argument(metavar="RUN_A", help="A run directory.", show_default=False)
    ],
    run_b: Annotated[
        Path, typer.Argument(metavar="RUN_B", help="Another run directory.", show_default=False)
    ],
    output: Annotated[
        Path,
        typer.Option(
            "--output", "-o", help="The plot's file; its suffix (.png or .svg) is its format."
        ),
    ] = Path("compare.png"),
    json_: Annotated[
        bool, typer.Option("--json", help="Print the comparison as JSON on stdout.")
    ] = False,
) -> None:
    """Compare two runs (summary.json and recording.tsrec of each): outcome, success metric,
    P2 contact force (mean, spread, coefficient of variation), peak force, contact losses,
    recoveries and time in one table, and both runs' contact force and f_d over time, with the
    metric, in one plot. Runs of different skills are compared with a warning. Exit 0, or 1 for
    a run that cannot be read."""
    from tactile_dsl.compare import compare_runs
    from tactile_dsl.compare_plot import plot_comparison

    if output.suffix.lower() not in (".png", ".svg"):
        raise TskillError(f"--output {output}: the file name must end in .png or .svg")
    comp = compare_runs(run_a, run_b)
    for line in comp.warnings:
        warn(line)
    if json_:
        typer.echo(json.dumps(comp.to_dict(), indent=2))
    else:
        Console(highlight=False).print(comparison_table(comp))
    plot_comparison(comp, output)
    typer.echo(f"wrote {output}", err=True)


def register(app: typer.Typer) -> None:
    app.command()(compare)
