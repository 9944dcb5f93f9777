"""``tskill``: validate, inspect and (in later versions) run tactile skills.

Every command delegates to one function of :mod:`tactile_dsl`. A user's mistake is printed as
``path:line:col: location: message`` lines and exits 1, never with a traceback; a bug of ours is
reported distinctly as an internal error (exit 70) with its traceback.
"""

from __future__ import annotations

import enum
import functools
import json
import math
import sys
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, ParamSpec, TypeVar

import typer
from rich.console import Console

from tactile_dsl import __version__
from tactile_dsl.errors import TskillError
from tactile_dsl.language.compiler import CheckResult, check_skill
from tactile_dsl.language.describe import policy_to_dict, policy_to_mermaid
from tactile_dsl.language.schema import json_schema_text

from .render import policy_tree

if TYPE_CHECKING:
    from rich.table import Table

    from tactile_dsl.runner import Progress

EXIT_INVALID = 1
EXIT_INTERNAL = 70  # EX_SOFTWARE

app = typer.Typer(
    name="tskill",
    help="Tactile disassembly skills for the Franka Panda, written as YAML files.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
    add_completion=False,
)

P = ParamSpec("P")
R = TypeVar("R")

SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="params.NAME=VALUE",
        help="Override a θ parameter of the skill (repeatable), e.g. --set params.press_force=6.",
    ),
]


def _console() -> Console:
    return Console(highlight=False)


def guarded(fn: Callable[P, R]) -> Callable[P, R]:
    """Report user errors without a traceback, and internal errors distinctly."""

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            return fn(*args, **kwargs)
        except (typer.Exit, typer.Abort, SystemExit, KeyboardInterrupt):
            raise
        except TskillError as exc:
            typer.echo(str(exc), err=True)
            raise typer.Exit(EXIT_INVALID) from None
        except Exception:
            typer.echo(
                "tskill: internal error (a bug in tskill, not in your skill file); please report "
                "it with the traceback below:\n" + traceback.format_exc().rstrip(),
                err=True,
            )
            raise typer.Exit(EXIT_INTERNAL) from None

    return wrapper


def _print_problems(result: CheckResult) -> None:
    for problem in result.problems:
        typer.echo(problem.format())


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"tskill {__version__}")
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


@app.command()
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
        _print_problems(result)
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


class ShowFormat(enum.StrEnum):
    tree = "tree"
    json = "json"
    mermaid = "mermaid"


@app.command()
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
        _print_problems(result)
        raise typer.Exit(EXIT_INVALID)
    for w in result.warnings:
        typer.echo(w.format(), err=True)
    if format_ is ShowFormat.json:
        typer.echo(json.dumps(policy_to_dict(result.policy), indent=2, ensure_ascii=False))
    elif format_ is ShowFormat.mermaid:
        typer.echo(policy_to_mermaid(result.policy), nl=False)
    else:
        _console().print(policy_tree(result.policy))


@app.command()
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


@app.command()
@guarded
def bench(
    json_: Annotated[bool, typer.Option("--json", help="Print the figures as JSON.")] = False,
    repeats: Annotated[int, typer.Option(min=1, help="Timed repeats (medians are reported).")] = 7,
    steps: Annotated[int, typer.Option(min=100, help="Steps per repeat.")] = 2000,
) -> None:
    """Time one control step (policy look-up + control law) against one bare mj_step of a
    Panda pressing a table, in one run, and print both with their ratio."""
    from tactile_dsl.bench import run_bench  # MuJoCo and pinocchio load only when needed

    result = run_bench(repeats=repeats, steps=steps)
    if json_:
        typer.echo(json.dumps(result.as_dict(), indent=2))
        return
    console = _console()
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


EXIT_FAILED = 3  # the skill ran but did not meet its success criterion


class Backend(enum.StrEnum):
    mujoco = "mujoco"
    franka = "franka"


class PlotFormat(enum.StrEnum):
    png = "png"
    svg = "svg"


class DynamicsChoice(enum.StrEnum):
    pinocchio = "pinocchio"
    libfranka = "libfranka"


class FrankaWrench(enum.StrEnum):
    exerted = "exerted"
    on_robot = "on-robot"


RunSetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="params.NAME=VALUE overrides a θ parameter, scene.NAME=VALUE a scene setting "
        "(repeatable), e.g. --set params.press_force=6 --set scene.inclination_deg=15.",
    ),
]


@app.command()
@guarded
def run(
    file: Annotated[Path, typer.Argument(help="Skill file.", show_default=False)],
    backend: Annotated[
        Backend,
        typer.Option(
            help="Where to run: mujoco (the simulated Panda) or franka (a Panda through "
            "pylibfranka, after a preflight)."
        ),
    ] = Backend.mujoco,
    robot_ip: Annotated[
        str | None,
        typer.Option(
            "--robot-ip",
            help="franka: the robot's address ('sim' for the simulated stand-in robot).",
        ),
    ] = None,
    task_pose: Annotated[
        str | None,
        typer.Option(
            "--task-pose",
            metavar="x,y,z,qw,qx,qy,qz",
            help="franka: the task frame in the robot's base frame [m, unit quaternion].",
        ),
    ] = None,
    dry_run: Annotated[
        bool,
        typer.Option("--dry-run", help="franka: run the loop with zero torque commands."),
    ] = False,
    dynamics: Annotated[
        DynamicsChoice | None,
        typer.Option(
            help="franka: the controller's dynamics model, pinocchio's (default) or the "
            "robot's own (libfranka's Model)."
        ),
    ] = None,
    franka_wrench: Annotated[
        FrankaWrench | None,
        typer.Option(
            "--franka-wrench",
            help="franka: what the robot's O_F_ext_hat_K is: the wrench the robot exerts "
            "(default, as robots report it) or the one applied to it (on-robot); check it with "
            "a dry run first (README).",
        ),
    ] = None,
    set_: RunSetOption = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="Run directory (default: runs/SKILL).")
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of the perception noise (0: none).")] = 0,
    viewer: Annotated[
        bool, typer.Option("--viewer", help="Show MuJoCo's viewer (needs a display).")
    ] = False,
    json_: Annotated[
        bool, typer.Option("--json", help="Print the summary as JSON on stdout.")
    ] = False,
    no_feedforward: Annotated[
        bool, typer.Option("--no-feedforward", help="Drop the feed-forward force term (Fig. 5).")
    ] = False,
    disturb: Annotated[
        list[str] | None,
        typer.Option(
            "--disturb", metavar="contact-loss@T", help="Pull the workpiece away at T [s]."
        ),
    ] = None,
    plot_format: Annotated[
        PlotFormat, typer.Option("--plot-format", help="png or svg.")
    ] = PlotFormat.png,
) -> None:
    """Run a skill on the simulated Panda. Exit 0 when it met its success criterion, 3 when it
    ran but failed, 1 for invalid input."""
    from tactile_dsl.runner import RunOptions, RunResult, parse_disturbance
    from tactile_dsl.runner import run_skill as run_in_simulation

    times = [parse_disturbance(d) for d in disturb or []]
    out_dir = out if out is not None else Path("runs") / file.stem
    options = RunOptions(
        overrides=set_ or [],
        out_dir=out_dir,
        seed=seed,
        feedforward=not no_feedforward,
        disturb_at=times,
        viewer=viewer,
        plot_format=plot_format.value,
        dry_run=dry_run,
    )
    if backend is Backend.franka:
        from tactile_dsl.hardware import parse_task_pose, run_on_robot

        if robot_ip is None:
            raise TskillError("--backend franka needs --robot-ip (the robot's address)")
        pose = parse_task_pose(task_pose) if task_pose is not None else None

        address = robot_ip

        def run_skill(
            file: Path, options: RunOptions, progress: Callable[[Progress], None] | None
        ) -> RunResult:
            return run_on_robot(
                file,
                options,
                address,
                task_pose=pose,
                dynamics="libfranka" if dynamics is DynamicsChoice.libfranka else "pinocchio",
                wrench_sign=-1.0 if franka_wrench is FrankaWrench.on_robot else 1.0,
            )
    else:
        franka_only = (robot_ip, task_pose, dynamics, franka_wrench)
        if dry_run or any(v is not None for v in franka_only):
            raise TskillError(
                "--robot-ip, --task-pose, --dynamics, --franka-wrench and --dry-run go with "
                "--backend franka"
            )

        def run_skill(
            file: Path, options: RunOptions, progress: Callable[[Progress], None] | None
        ) -> RunResult:
            return run_in_simulation(file, options, progress)

    console = Console(highlight=False, stderr=json_)
    live_state: dict[str, Progress] = {}
    show_live = console.is_terminal and not json_

    def progress(p: Progress) -> None:
        live_state["p"] = p

    if show_live:
        from rich.live import Live

        with Live(console=console, refresh_per_second=8, transient=True) as live:
            import threading

            done = threading.Event()

            def refresh() -> None:
                while not done.wait(0.125):
                    if "p" in live_state:
                        live.update(_live_table(live_state["p"]))

            thread = threading.Thread(target=refresh, daemon=True)
            thread.start()
            try:
                result = run_skill(file, options, progress)
            finally:
                done.set()
                thread.join()
    else:
        result = run_skill(file, options, None)
    s = result.summary
    if json_:
        typer.echo(json.dumps(s, indent=2))
    else:
        _summary_table(console, s, out_dir)
    if s["success"] is None:
        typer.echo(f"tskill: {s['reason']}", err=True)  # ran to its end; judge the outcome
    elif not result.success:
        raise typer.Exit(EXIT_FAILED)


@app.command()
@guarded
def preflight(
    file: Annotated[Path, typer.Argument(help="Skill file.", show_default=False)],
    set_: RunSetOption = None,
    no_feedforward: Annotated[
        bool, typer.Option("--no-feedforward", help="As `tskill run --no-feedforward` will run.")
    ] = False,
    task_pose: Annotated[
        str | None,
        typer.Option(
            "--task-pose",
            metavar="x,y,z,qw,qx,qy,qz",
            help="The workpiece's task frame in the robot's base frame [m, unit quaternion], "
            "as the run on the robot will be given it (default: where the scene puts it).",
        ),
    ] = None,
    json_: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
) -> None:
    """Simulate the skill with these parameters, its workpiece at the task pose, and check it
    succeeds within every limit of the Panda (joint torques and torque rate, external joint
    torques and contact wrench below the reflex thresholds, joint limits and speeds, Cartesian
    speeds, the loop's compute time); record a pass, which `tskill run --backend franka`
    requires. Exit 0 passed, 3 failed."""
    from rich.table import Table

    from tactile_dsl.hardware import parse_task_pose
    from tactile_dsl.hardware import preflight as run_preflight

    pose = parse_task_pose(task_pose) if task_pose is not None else None
    report = run_preflight(file, set_ or [], feedforward=not no_feedforward, task_pose=pose)
    if json_:
        typer.echo(json.dumps(report.as_dict(), indent=2))
    else:
        table = Table(title=f"preflight of {file}: {'passed' if report.passed else 'FAILED'}")
        for col in ("check", "value", "limit", "margin", ""):
            table.add_column(col)
        for c in report.checks:
            table.add_row(
                c["check"],
                str(c.get("value", "")),
                str(c.get("limit", "")),
                f"{c['margin']} {c.get('unit', '')}" if "margin" in c else "",
                "ok" if c["ok"] else "EXCEEDED",
            )
        _console().print(table)
    if not report.passed:
        raise typer.Exit(EXIT_FAILED)


def _live_table(p: Progress) -> Table:
    from rich.table import Table

    table = Table(show_header=True, header_style="bold")
    for col in ("t [s]", "primitive", "μ", "contact force [N]", "progress"):
        table.add_column(col)
    table.add_row(
        f"{p.t:7.2f}",
        f"{p.kind} {p.primitive}",
        str(p.mu),
        f"{p.force_n:6.2f}",
        f"{p.metric:.3g} / {p.target:g} {p.unit}",
    )
    return table


def _summary_table(console: Console, s: dict[str, object], out_dir: Path) -> None:
    from rich.table import Table

    table = Table(title=f"{s['skill']} on {s['backend']} ({s['scene']})", show_header=False)
    table.add_column(style="bold")
    table.add_column()
    ok = "[green]success[/green]" if s["success"] else f"[red]failed[/red]: {s['reason']}"
    table.add_row("result", ok)
    outcome = s["outcome"]
    assert isinstance(outcome, dict)
    table.add_row("outcome", ", ".join(f"{k} = {v:.4g}" for k, v in outcome.items()))
    cf = s["contact_force_n"]
    assert isinstance(cf, dict)
    table.add_row(
        "contact force",
        f"P2 mean {cf['mean_apply']:.2f} ± {cf['std_apply']:.2f} N, max {cf['max']:.2f} N",
    )
    table.add_row("contact losses / recoveries", f"{s['contact_losses']} / {s['recoveries']}")
    lim = s["limits"]
    assert isinstance(lim, dict)
    table.add_row(
        "limits acted",
        f"torque {lim['torque_clipped_steps']} steps, torque rate "
        f"{lim['torque_rate_clipped_steps']} steps, max |τ|/τ_max {lim['max_torque_ratio']:.2f}",
    )
    phases = s["phases"]
    assert isinstance(phases, list)
    table.add_row("primitives run", str(len(phases)))
    table.add_row(
        "time",
        f"{s['sim_time_s']:.1f} s simulated in {s['wall_time_s']:.1f} s "
        f"(× {s['real_time_factor']} real time)",
    )
    table.add_row("run directory", f"{out_dir}/ (summary.json, recording.tsrec, plot)")
    console.print(table)


@app.command()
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


@app.command()
@guarded
def plot(
    run_dir: Annotated[
        Path, typer.Argument(metavar="RUN", help="Run directory or recording file.")
    ],
    output: Annotated[
        Path | None, typer.Option("--output", "-o", help="Image file (.png or .svg).")
    ] = None,
    format_: Annotated[PlotFormat, typer.Option("--format", help="png or svg.")] = PlotFormat.png,
) -> None:
    """Redraw a run's plot (the layout of the seed's Figs. 4–7)."""
    from tactile_dsl.plot import plot_run
    from tactile_dsl.recording import resolve_recording_path

    target = output or resolve_recording_path(run_dir).parent / f"plot.{format_.value}"
    plot_run(run_dir, target)
    typer.echo(f"wrote {target}", err=True)


@app.command()
@guarded
def record(
    scene: Annotated[str, typer.Option("--scene", help="Scene: unscrew, lever or cut.")],
    operator: Annotated[
        str,
        typer.Option(
            "--operator",
            metavar="FILE",
            help="Scripted operator file (demos/*.operator.yaml); 'keyboard:FILE' for the "
            "keyboard in MuJoCo's viewer (needs a display), 'spacemouse:FILE' for a 3D mouse "
            "(tskill[spacemouse]), with FILE's tool, gains and scene.",
        ),
    ],
    out: Annotated[Path, typer.Option("--out", help="Directory for the recording.")],
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", metavar="scene.NAME=VALUE", help="Override a scene setting."),
    ] = None,
    json_: Annotated[
        bool, typer.Option("--json", help="Print the summary as JSON on stdout.")
    ] = False,
    force: Annotated[
        bool, typer.Option("--force", help="Replace a recording already in --out.")
    ] = False,
) -> None:
    """Record a teleoperated demonstration: the operator steers the impedance-controlled Panda
    with velocity commands (the seed's haptic joystick); the motion and the contact wrench are
    recorded as `tskill run` records them."""
    from rich.table import Table

    from tactile_dsl.runner import _split_overrides
    from tactile_dsl.teach.record import record as record_session

    params, settings = _split_overrides(set_ or [])
    if params:
        raise TskillError("tskill record takes only scene.NAME=VALUE settings")
    keyboard = operator.startswith("keyboard:")
    spacemouse = operator.startswith("spacemouse:")
    path = operator.removeprefix("keyboard:").removeprefix("spacemouse:")
    result = record_session(
        path,
        out,
        scene_name=scene,
        settings=settings,
        keyboard=keyboard,
        spacemouse=spacemouse,
        force=force,
    )
    s = result.summary
    if json_:
        typer.echo(json.dumps(s, indent=2))
    else:
        console = _console()
        table = Table(title=f"demonstration in the {s['scene']} scene", show_header=False)
        for key, value in s["outcome"].items():
            table.add_row(key, f"{value:g}")
        f = s["contact_force_n"]
        table.add_row("contact force", f"{f['mean_in_contact']:.2f} N (max {f['max']:.1f})")
        table.add_row("duration", f"{s['sim_time_s']:.3f} s (x{s['real_time_factor']} real time)")
        table.add_row("recording", str(out))
        console.print(table)


@app.command()
@guarded
def teach(
    recording: Annotated[
        Path,
        typer.Argument(
            help="A directory written by `tskill run`/`tskill record`, a recording file, an "
            "exported CSV, or a ROS 2 bag directory (sqlite3 or MCAP).",
            show_default=False,
        ),
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Skill file to write.")],
    template: Annotated[
        Path | None,
        typer.Option(
            "--template",
            help="Skill whose tool, gains, transitions, repeat, limits and success to keep.",
        ),
    ] = None,
    name: Annotated[
        str | None, typer.Option("--name", help="Skill name (default: file stem).")
    ] = None,
    episode: Annotated[
        int, typer.Option("--episode", min=1, help="Which contact episode to teach from.")
    ] = 1,
    pose_topic: Annotated[
        str | None,
        typer.Option(
            "--pose-topic",
            help="ROS 2 bag: geometry_msgs/msg/PoseStamped topic [default: /tskill/tool_pose].",
        ),
    ] = None,
    wrench_topic: Annotated[
        str | None,
        typer.Option(
            "--wrench-topic",
            help="ROS 2 bag: geometry_msgs/msg/WrenchStamped topic [default: /tskill/tool_wrench].",
        ),
    ] = None,
    report: Annotated[
        Path | None, typer.Option("--report", help="Write the fit's report into this directory.")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite OUTPUT.")] = False,
) -> None:
    """Teach a skill from a demonstration: segment it by contact into P1–P3, fit each
    primitive's DMP and P2's force model, and write a skill file that `tskill validate`
    accepts and `tskill run` executes."""
    import re

    from tactile_dsl.language.compiler import check_document
    from tactile_dsl.language.source import parse_source_text
    from tactile_dsl.teach.report import write_report
    from tactile_dsl.teach.teach import teach as teach_skill

    if output.exists() and not force:
        raise TskillError(f"{output}: exists; give --force to overwrite it")
    skill_name = name or re.sub(r"[^A-Za-z0-9_]", "_", output.stem.split(".")[0]) or "taught"
    if not re.match(r"[A-Za-z_]", skill_name):
        skill_name = f"taught_{skill_name}"
    result = teach_skill(
        recording,
        name=skill_name,
        template=template,
        episode=episode - 1,
        pose_topic=pose_topic,
        wrench_topic=wrench_topic,
    )
    check = check_document(parse_source_text(result.text, str(output)))
    if not check.ok:
        # what was learned does not fit the template's sections (its force thresholds, limits)
        source = f"the template {template}" if template is not None else "the defaults"
        raise TskillError(
            f"{recording}: what was taught does not fit {source}; nothing was written:\n"
            + "\n".join(p.format() for p in check.errors)
        )

    try:
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(result.text, encoding="utf-8")
    except OSError as exc:
        raise TskillError(f"{output}: cannot write: {exc.strerror or exc}") from None
    if report is not None:
        write_report(result, report)
    for f in result.primitives:
        typer.echo(
            f"{f.id:>10} {f.kind:<18} {f.start_s:8.3f}–{f.end_s:8.3f} s  RMSE "
            f"{f.rmse_position_m * 1e3:.3f} mm, {math.degrees(f.rmse_orientation_rad):.3f}°"
            + (f", {f.rmse_force_n:.2f} N" if f.force is not None else ""),
            err=True,
        )
    typer.echo(
        f"wrote {output} ({len(result.segmentation.episodes)} contact episode(s) found)", err=True
    )


def main() -> None:
    """Console-script entry point."""
    sys.exit(app())


if __name__ == "__main__":
    main()
