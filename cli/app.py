"""``tskill``: validate, inspect, run, preflight, record and teach tactile skills.

The root of the command line: the commands are registered from one module per group
(:mod:`.language`, :mod:`.run`, :mod:`.recording`, :mod:`.compare`, :mod:`.teach`,
:mod:`.sweep`, :mod:`.tune`, :mod:`.bench`), each of which
delegates to :mod:`tactile_dsl`; :mod:`.errors` says how a user's mistake, a bug and an
interruption are reported.
"""

from __future__ import annotations

from typing import Annotated

import typer

import tactile_dsl

from . import bench, compare, language, recording, run, sweep, teach, tune
from .errors import EXIT_FAILED, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_INVALID, EXIT_WARNED

__all__ = [
    "EXIT_FAILED",
    "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
    "EXIT_INVALID",
    "EXIT_WARNED",
    "app",
]

app = typer.Typer(
    name="tskill",
    help="Tactile disassembly skills for the Franka Panda, written as YAML files.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    # plain help text: rich markup would swallow the bracketed units and defaults ([s], [m])
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
    add_completion=False,
)


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"tskill {tactile_dsl.__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            callback=_version_callback,
            is_eager=True,
            help="Show the version and exit.",
        ),
    ] = False,
) -> None:
    """Tactile disassembly skills for the Franka Panda, written as YAML files."""


for group in (language, run, recording, compare, teach, sweep, tune, bench):
    group.register(app)
