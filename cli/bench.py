"""``tskill bench``: the control step and the closed loop timed against a bare ``mj_step``."""

from __future__ import annotations

import json
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from .errors import guarded

__all__ = ["register"]


@guarded
def bench(
    json_: Annotated[bool, typer.Option("--json", help="Print the figures as JSON.")] = False,
    repeats: Annotated[
        int, typer.Option(min=1, max=1000, help="Timed repeats (medians are reported).")
    ] = 7,
    steps: Annotated[int, typer.Option(min=100, max=1_000_000, help="Steps per repeat.")] = 2000,
    startup: Annotated[
        bool,
        typer.Option(
            "--startup/--no-startup",
            help="Also time the start-up: `tskill validate` of one file, and a run's first "
            "control step after its process started (3 fresh processes each).",
        ),
    ] = True,
    franka_cycles: Annotated[
        int,
        typer.Option(
            min=1000, max=10_000_000, help="Cycles of the Franka path (1 ms of robot time each)."
        ),
    ] = 60_000,
) -> None:
    """Time one control step (policy look-up + control law) against one bare mj_step of a
    Panda pressing a table, in one run, and print both with their ratio, the machine it ran on
    and the start-up (a validate, and a run's way to its first control step)."""
    # MuJoCo and pinocchio load only when needed
    from tactile_dsl.bench import ACCEPTANCE, run_bench

    result = run_bench(repeats=repeats, steps=steps, startup=startup, franka_cycles=franka_cycles)
    if json_:
        typer.echo(json.dumps(result.as_dict(), indent=2))
        return
    console = Console(highlight=False)
    console.print(f"machine: {escape(result.machine.describe())}")
    console.print(
        f"bare mj_step (Panda pressing a table, {result.contact_force_n:.2f} N): "
        f"{result.mj_step_us:.2f} µs"
    )
    console.print(
        f"control step (policy look-up + force/impedance law): "
        f"{result.control_step_us:.2f} µs  "
        f"(p99 {result.control_step_p99_us:.1f} µs, p99.9 {result.control_step_p999_us:.1f} µs)"
    )
    console.print(
        f"ratio control / mj_step: {result.control_to_mj_step_ratio:.2f}  "
        f"(medians of {result.repeats} repeats × {result.steps_per_repeat} steps)"
    )
    console.print(
        f"closed loop (sensing + policy + control + mj_step): {result.closed_loop_step_us:.2f} µs, "
        f"ratio to mj_step {result.closed_loop_to_mj_step_ratio:.2f}"
    )
    console.print(
        f"Franka path (pylibfranka stand-in, {result.franka_path_cycles} cycles): control step "
        f"p50 {result.franka_path_control_step_p50_us:.1f} µs, "
        f"p99.9 {result.franka_path_control_step_p999_us:.1f} µs, "
        f"max {result.franka_path_control_step_max_us:.1f} µs; whole cycle p99.9 "
        f"{result.franka_path_cycle_p999_us:.1f} µs (the stand-in's own time left out), "
        f"{result.franka_path_cycles_over_1ms} over 1 ms"
    )
    if result.validate_s is not None:
        first = result.start_to_first_step_s
        console.print(
            f"start-up: tskill validate {result.validate_s:.2f} s; a run's first control step "
            + (f"{first:.2f} s" if first is not None else "(not known on this OS)")
            + " after its process started (medians of 3 fresh processes)"
        )
    table = Table(title="targets", title_justify="left", box=None, pad_edge=False)
    for name in ("figure", "measured", "target", ""):
        table.add_column(name, justify="left" if name == "figure" else "right")
    figures = result.as_dict()
    for field, label, limit in ACCEPTANCE:
        value = figures[field]
        if value is None:
            table.add_row(label, "-", f"≤ {limit:g}", "not measured")
            continue
        table.add_row(label, f"{value:g}", f"≤ {limit:g}", "met" if value <= limit else "NOT met")
    console.print(table)


def register(app: typer.Typer) -> None:
    app.command()(bench)
