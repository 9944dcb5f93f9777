"""``tskill validate``, ``show`` and ``schema``: the language's commands (no simulation is
loaded for them)."""

from __future__ import annotations

import enum
import json
from pathlib import Path
from typing import Annotated

import typer

from tactile_dsl.errors import TskillError
from tactile_dsl.language.compiler import check_skill
from tactile_dsl.language.describe import policy_to_dict, policy_to_mermaid
from tactile_dsl.language.schema import json_schema_text

from .errors import EXIT_INVALID, guarded, print_problems

__all__ = ["register"]

SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="params.NAME=VALUE",
        help="Override a θ parameter of the skill (repeatable), e.g. --set params.press_force=6.",
    ),
]


class ShowFormat(enum.StrEnum):
    tree = "tree"
    json = "json"
    mermaid = "mermaid"


@guarded
def validate(
    files: Annotated[list[Path], typer.Argument(help="Skill files to check.", show_default=False)],
    set_: SetOption = None,
    strict: Annotated[bool, typer.Option("--strict", help="Count warnings as errors.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print problems only.")] = False,
) -> None:
    """Check skill files: syntax, types, references, primitive order and limits.

    Prints every problem as path:line:col: location: message. Exits 0 when all files are valid,
    1 when any is not.
    """
    failed = 0
    for path in files:
        result = check_skill(path, set_ or [])
        print_problems(result)
        bad = not result.ok or (strict and bool(result.warnings))
        failed += bad
        if not quiet and not bad:
            warn = (
                f" ({len(result.warnings)} warning{'s' * (len(result.warnings) != 1)})"
                if result.warnings
                else ""
            )
            typer.echo(f"{path}: valid{warn}")
    if not quiet:
        if failed:
            typer.echo(f"{failed} of {len(files)} file{'s' * (len(files) != 1)} invalid")
        else:
            typer.echo(f"{len(files)} file{'s' * (len(files) != 1)} valid")
    if failed:
        raise typer.Exit(EXIT_INVALID)


@guarded
def show(
    file: Annotated[Path, typer.Argument(help="Skill file.", show_default=False)],
    format_: Annotated[
        ShowFormat,
        typer.Option("--format", "-f", help="tree, json, or mermaid (the state machine)."),
    ] = ShowFormat.tree,
    set_: SetOption = None,
) -> None:
    """Print the compiled policy: primitives, transitions and resolved parameters."""
    result = check_skill(file, set_ or [])
    if result.policy is None:
        print_problems(result)
        raise typer.Exit(EXIT_INVALID)
    for w in result.warnings:
        typer.echo(w.format(), err=True)
    if format_ is ShowFormat.json:
        typer.echo(json.dumps(policy_to_dict(result.policy), indent=2, ensure_ascii=False))
    elif format_ is ShowFormat.mermaid:
        typer.echo(policy_to_mermaid(result.policy), nl=False)
    else:
        from rich.console import Console  # only here: validate and schema print plain text

        from .render import policy_tree

        Console(highlight=False).print(policy_tree(result.policy))


@guarded
def schema(
    output: Annotated[
        Path | None, typer.Option("--output", "-o", help="Write the JSON Schema to this file.")
    ] = None,
) -> None:
    """Print (or write) the JSON Schema of skill files, for editors."""
    text = json_schema_text()
    if output is None:
        typer.echo(text, nl=False)
        return
    try:
        output.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise TskillError(f"{output}: cannot write: {exc.strerror or exc}") from None
    typer.echo(f"wrote {output}", err=True)


def register(app: typer.Typer) -> None:
    app.command()(validate)
    app.command()(show)
    app.command()(schema)
