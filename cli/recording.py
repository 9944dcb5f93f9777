"""``tskill export`` and ``tskill plot``: a run's recording as CSV, and its plot redrawn."""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Annotated

import typer

from tactile_dsl.errors import TskillError

from .errors import guarded, warn

__all__ = ["register"]


class PlotFormat(enum.StrEnum):
    png = "png"
    svg = "svg"


@guarded
def export(
    run_dir: Annotated[
        Path, typer.Argument(metavar="RUN", help="Run directory or recording file.")
    ],
    csv: Annotated[Path, typer.Option("--csv", help="CSV file to write.")],
) -> None:
    """Write a run's recording as CSV (t, pose, wrench, f_d, primitive, μ, ρ, task state).

    A damaged recording is read as far as it is good: what is damaged, and from which row (rows
    counted from 0, the first after the header), is a warning on stderr, and the exit code 0.
    Nothing usable (an unusable header, a column the CSV needs missing, no usable row): exit 1,
    no CSV written."""
    from tactile_dsl.recording import CSV_COLUMNS, write_csv
    from tactile_dsl.recording_reader import read_recording

    rec = read_recording(run_dir, needs=CSV_COLUMNS, min_rows=1)
    for damage in rec.damage:
        warn(damage.format())
    n = write_csv(rec, csv)  # written whole, or a TskillError naming the file
    typer.echo(f"wrote {n} rows to {csv}", err=True)


def plot_target(run_file: Path, output: Path | None, format_: PlotFormat | None) -> Path:
    """Where the plot goes and in which format: ``output``'s suffix decides (``--format``, if
    given, must agree); without ``output``, ``plot.FORMAT`` beside the recording (png by
    default)."""
    if output is None:
        return run_file.parent / f"plot.{(format_ or PlotFormat.png).value}"
    suffix = output.suffix.lower().lstrip(".")
    if suffix not in {f.value for f in PlotFormat}:
        raise TskillError(f"--output {output}: the file name must end in .png or .svg")
    if format_ is not None and format_.value != suffix:
        raise TskillError(
            f"--output {output} is {suffix.upper()} but --format {format_.value} was given; "
            "give one of them"
        )
    return output


@guarded
def plot(
    run_dir: Annotated[
        Path, typer.Argument(metavar="RUN", help="Run directory or recording file.")
    ],
    output: Annotated[
        Path | None,
        typer.Option("--output", "-o", help="Image file; its suffix (.png or .svg) is its format."),
    ] = None,
    format_: Annotated[
        PlotFormat | None,
        typer.Option("--format", help="png or svg, for the plot beside the recording."),
    ] = None,
) -> None:
    """Redraw a run's plot (the layout of the seed's Figs. 4–7).

    A damaged recording is read as far as it is good: what is damaged, and from which row (rows
    counted from 0, the first after the header), is a warning on stderr, and the exit code 0.
    Nothing usable (an unusable header, a column the plot needs missing, fewer than two usable
    rows): exit 1, no plot written."""
    from tactile_dsl.plot import plot_recording, read_for_plot
    from tactile_dsl.recording_reader import resolve_recording_path

    target = plot_target(resolve_recording_path(run_dir), output, format_)
    rec = read_for_plot(run_dir)
    for damage in rec.damage:
        warn(damage.format())
    plot_recording(rec, target)
    typer.echo(f"wrote {target}", err=True)


def register(app: typer.Typer) -> None:
    app.command()(export)
    app.command()(plot)
