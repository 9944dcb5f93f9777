"""``tskill``: validate, inspect, run, preflight, record and teach tactile skills.

The root of the command line: the commands are registered from one module per group
(:mod:`.language`, :mod:`.run`, :mod:`.recording`, :mod:`.compare`, :mod:`.teach`,
:mod:`.sweep`, :mod:`.tune`, :mod:`.bench`), each of which
delegates to :mod:`tactile_dsl`; :mod:`.errors` says how a user's mistake, a bug and an
interruption are reported.

A command imports only its own group (:func:`app_for`): ``tskill validate`` loads neither the
simulation's commands nor their libraries. :data:`app`, every group, is made on first use.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from typing import Annotated

import typer

import tactile_dsl

from .errors import EXIT_FAILED, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_INVALID, EXIT_WARNED

__all__ = [
    "EXIT_FAILED",
    "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
    "EXIT_INVALID",
    "EXIT_WARNED",
    "GROUPS",
    "app",
    "app_for",
]

GROUPS: dict[str, tuple[str, ...]] = {
    "language": ("validate", "show", "schema"),
    "run": ("run", "preflight"),
    "recording": ("export", "plot"),
    "compare": ("compare",),
    "teach": ("record", "teach"),
    "sweep": ("sweep",),
    "tune": ("tune",),
    "bench": ("bench",),
}
"""Each group's module (in this package) and the commands it registers, in help's order."""


def _new_app() -> typer.Typer:
    root = typer.Typer(
        name="tskill",
        help="Tactile disassembly skills for the Franka Panda, written as YAML files.",
        no_args_is_help=True,
        pretty_exceptions_enable=False,
        # plain help text: rich markup would swallow the bracketed units and defaults ([s], [m])
        rich_markup_mode=None,
        context_settings={"help_option_names": ["-h", "--help"]},
        add_completion=False,
    )
    root.callback()(_root)
    return root


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"tskill {tactile_dsl.__version__}")
        raise typer.Exit()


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


def app_for(args: Sequence[str]) -> typer.Typer:
    """The command line for ``args`` (``sys.argv[1:]``): its command's group alone when the
    first argument names a command, every group otherwise (help, a mistyped command)."""
    first = next(iter(args), "")
    groups = [g for g, commands in GROUPS.items() if first in commands] or list(GROUPS)
    root = _new_app()
    for group in groups:
        importlib.import_module(f"{__package__}.{group}").register(root)
    return root


app: typer.Typer  # every group: made by the module's __getattr__ on first use


def __getattr__(name: str) -> typer.Typer:
    """:data:`app`, with every group, made on first use."""
    if name == "app":
        global app
        app = app_for(())
        return app
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
