"""``tskill tune``: θ tuned by CMA-ES over a sweep's variations, the tuned copy written."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from tactile_dsl.errors import TskillError

from .errors import EXIT_FAILED, guarded
from .run import PlantChoice
from .sweep import (
    PlantOption,
    RayOption,
    SampleSeedOption,
    SamplesOption,
    SeedsOption,
    SetOption,
    SweepProgress,
    VaryOption,
    WorkersOption,
    check_executor_options,
    interrupted_exit,
    require_option,
    wide_console,
)

__all__ = ["register"]


@guarded
def tune(
    file: Annotated[Path, typer.Argument(help="Skill file.", show_default=False)],
    param: Annotated[
        list[str],
        typer.Option(
            "--param",
            metavar="NAME=LOW:HIGH",
            help="A θ parameter (one number) to tune within [LOW, HIGH] (repeatable).",
        ),
    ],
    objective: Annotated[
        str,
        typer.Option(
            "--objective",
            help="lexicographic (success rate, then P2 force-tracking error, then time), "
            "success, tracking or time.",
        ),
    ] = "lexicographic",
    budget: Annotated[
        int,
        typer.Option(
            "--budget", min=1, help="Runs the search may make (the file's own θ included)."
        ),
    ] = 200,
    popsize: Annotated[
        int | None,
        typer.Option("--popsize", help="CMA-ES candidates per generation (default: cma's)."),
    ] = None,
    search_seed: Annotated[
        int, typer.Option("--search-seed", min=0, help="The seed of CMA-ES's draws.")
    ] = 0,
    vary: VaryOption = None,
    set_: SetOption = None,
    seeds: SeedsOption = "5",
    check_seeds: Annotated[
        int,
        typer.Option(
            "--check-seeds",
            min=1,
            help="Fresh seeds (after the tuning seeds) the tuned θ is checked on.",
        ),
    ] = 20,
    samples: SamplesOption = None,
    sample_seed: SampleSeedOption = 0,
    plant: PlantOption = PlantChoice.realistic,
    workers: WorkersOption = None,
    ray: RayOption = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="Tune directory (default: tunes/SKILL).")
    ] = None,
    output: Annotated[
        Path | None,
        typer.Option("--output", help="The tuned skill file (default: OUT/SKILL.tuned.yaml)."),
    ] = None,
    require: Annotated[
        float | None,
        require_option("Exit 3 when the tuned θ succeeds less often than RATE (0-1), fresh seeds."),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Overwrite the tuned file if it exists.")
    ] = False,
    json_: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
) -> None:
    """Tune θ parameters of a skill in simulation: CMA-ES over the box given, each candidate
    measured on the same runs (the --vary cells at the --seeds), ranked by the objective;
    the best checked on fresh seeds; write the tuned copy of the file (with a comment saying
    how it was tuned and how well it did), OUT/convergence.png and OUT/tune.json. Re-running
    with the same --out replays the runs it holds. Exit 0, 3 when --require is not met, 1 for
    invalid input, 130 interrupted."""
    from tactile_dsl.sweep import build_plan, open_executor, parse_seeds, parse_vary
    from tactile_dsl.tune import OBJECTIVES, check_params, parse_param
    from tactile_dsl.tune import tune as run_tune

    check_executor_options(workers, ray)
    goal = OBJECTIVES.get(objective)
    if goal is None:
        raise TskillError(f"--objective {objective}: one of {', '.join(OBJECTIVES)}")
    varies = [parse_vary(t) for t in vary or []]
    tuning_seeds = parse_seeds(seeds)
    plan = build_plan(
        file,
        varies,
        tuning_seeds,
        plant.value,
        fixed=set_ or [],
        samples=samples,
        sample_seed=sample_seed,
    )
    params = check_params(file, [parse_param(p) for p in param], plan)
    fresh = tuple(range(tuning_seeds[-1] + 1, tuning_seeds[-1] + 1 + check_seeds))
    out_dir = out if out is not None else Path("tunes") / file.stem
    target = output if output is not None else out_dir / f"{file.stem}.tuned{file.suffix}"
    _check_output(file, target, force)
    executor = open_executor(workers, ray)
    err = Console(highlight=False, stderr=True)
    per = len(plan.cells) * len(plan.seeds)
    err.print(
        f"tune of {file}: {', '.join(p.name for p in params)}; each candidate {per} runs "
        f"({len(plan.cells)} cell(s) × {len(plan.seeds)} seed(s)), budget {budget} runs, then "
        f"{len(plan.cells) * len(fresh)} check runs; on {executor.describe()}, into {out_dir}/"
    )
    progress = SweepProgress(err)
    try:
        with progress:
            result = run_tune(
                file,
                plan,
                params,
                goal,
                budget,
                executor,
                out_dir,
                check_seeds=fresh,
                popsize=popsize,
                search_seed=search_seed,
                tuned_path=target,
                listener=progress,
            )
    except KeyboardInterrupt:
        raise interrupted_exit(out_dir, progress.done, progress.total) from None
    finally:
        executor.close()
    best, start, check = result.best, result.start, result.check
    met = require is None or check.rate >= require
    if json_:
        report = json.loads((out_dir / "tune.json").read_text(encoding="utf-8"))
        typer.echo(json.dumps({**report, "require": require, "met": met}, indent=2))
    else:
        table = Table(title=f"tune of {file} ({goal.name}; stopped by {result.stopped})")
        for col in ("", *(p.name for p in params), "success", "P2 err", "time"):
            table.add_column(col, justify="right")

        for label, theta, m in (
            ("the file's θ", start.theta, start.measured),
            (f"tuned (generation {best.generation})", best.theta, best.measured),
            (f"tuned, seeds {fresh[0]}-{fresh[-1]}", best.theta, check),
        ):
            table.add_row(
                label,
                *(f"{theta[p.name]:g}" for p in params),
                f"{m.successes}/{m.runs}",
                "-" if math.isnan(m.tracking_percent) else f"{m.tracking_percent:.1f} %",
                "-" if math.isnan(m.time_s) else f"{m.time_s:.1f} s",
            )
        wide_console().print(table)
        err.print(
            f"{result.runs_used} search runs in {len(result.candidates)} candidates; tuned "
            f"file: {result.tuned_file}; convergence: {result.figure}"
        )
    if not met:
        typer.echo(
            f"tskill: the tuned θ succeeded {check.successes} of {check.runs} on fresh seeds, "
            f"below --require {require:g}",
            err=True,
        )
        raise typer.Exit(EXIT_FAILED)


def _check_output(source: Path, target: Path, force: bool) -> None:
    """Before any run: the tuned file can be written where it goes, and overwrites nothing
    unless told to (never the source)."""
    from tactile_dsl.writing import check_directory

    if target.exists() and target.resolve() == source.resolve():
        raise TskillError(f"--output {target}: is the skill file being tuned; write a copy")
    if target.is_dir():
        raise TskillError(f"--output {target}: is a directory; give the tuned file's name")
    if target.exists() and not force:
        raise TskillError(f"{target}: exists; give --force to overwrite it, or another --output")
    check_directory(target.parent)  # (made when missing: the tune ends by writing there)


def register(app: typer.Typer) -> None:
    app.command()(tune)
