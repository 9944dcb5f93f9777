"""``tskill export`` and ``tskill plot``: a run's recording as CSV, and its plot redrawn."""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Annotated

import typer

from tactile_dsl.errors import TskillError

from .errors import guarded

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
    """Write a run's recording as CSV (t, pose, wrench, f_d, primitive, μ, ρ, task state)."""
    from tactile_dsl.recording import read_recording, write_csv

    try:
        n = write_csv(read_recording(run_dir), csv)
    except OSError as exc:
        raise TskillError(f"{csv}: cannot write: {exc.strerror or exc}") from None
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
    """Redraw a run's plot (the layout of the seed's Figs. 4–7)."""
    from tactile_dsl.plot import plot_run
    from tactile_dsl.recording import resolve_recording_path

    target = plot_target(resolve_recording_path(run_dir), output, format_)
    plot_run(run_dir, target)
    typer.echo(f"wrote {target}", err=True)


def register(app: typer.Typer) -> None:
    app.command()(export)
    app.command()(plot)
