"""``tskill run`` and ``tskill preflight``: a skill on the simulated Panda or on a robot."""

from __future__ import annotations

import enum
import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from tactile_dsl.errors import TskillError

from .errors import EXIT_FAILED, EXIT_WARNED, guarded
from .franka_options import FrankaWrench, wrench_sign
from .recording import PlotFormat

if TYPE_CHECKING:  # the run package loads MuJoCo: imported when a command runs
    from tactile_dsl.run import RunSummary
    from tactile_dsl.run.tracking import ForceTracking

__all__ = ["register"]


class BackendChoice(enum.StrEnum):
    mujoco = "mujoco"
    franka = "franka"


class DynamicsChoice(enum.StrEnum):
    pinocchio = "pinocchio"
    libfranka = "libfranka"


class Baseline(enum.StrEnum):
    impedance = "impedance"


class PlantChoice(enum.StrEnum):
    ideal = "ideal"
    realistic = "realistic"


RunSetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="params.NAME=VALUE overrides a θ parameter, scene.NAME=VALUE a scene setting, "
        "plant.NAME=VALUE a knob of the simulated plant (repeatable), e.g. --set "
        "params.press_force=6 --set scene.inclination_deg=15.",
    ),
]
TaskPoseOption = Annotated[
    str | None,
    typer.Option(
        "--task-pose",
        metavar="x,y,z,qw,qx,qy,qz",
        help="The workpiece's task frame in the robot's base frame [m, unit quaternion] "
        "(franka; for preflight: as the run on the robot will be given it, default: where the "
        "scene puts it).",
    ),
]


@guarded
def run(
    file: Annotated[Path, typer.Argument(help="Skill file.", show_default=False)],
    backend: Annotated[
        BackendChoice,
        typer.Option(
            help="Where to run: mujoco (the simulated Panda) or franka (a Panda through "
            "pylibfranka, after a preflight)."
        ),
    ] = BackendChoice.mujoco,
    robot_ip: Annotated[
        str | None,
        typer.Option(
            "--robot-ip",
            help="franka: the robot's address ('sim' for the simulated stand-in robot).",
        ),
    ] = None,
    task_pose: TaskPoseOption = None,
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
    seed: Annotated[
        int,
        typer.Option(
            min=0,
            max=2**32 - 1,
            help="Seed of the plant's random draws (the perception error, the wrench estimate's "
            "bias and noise); the ideal plant draws nothing.",
        ),
    ] = 0,
    plant: Annotated[
        PlantChoice | None,
        typer.Option(
            help="mujoco: the simulated robot's imperfections: ideal (the controller's own "
            "model, the exact wrench, the task frame where it is) or realistic (the Panda's "
            "wrench estimate's noise, bias, low-pass and delay, a misperceived task frame; "
            "README); each knob changed with --set plant.NAME=V. Default: the skill's "
            "simulation.plant, else ideal.",
        ),
    ] = None,
    viewer: Annotated[
        bool, typer.Option("--viewer", help="Show MuJoCo's viewer (needs a display).")
    ] = False,
    json_: Annotated[
        bool, typer.Option("--json", help="Print the summary as JSON on stdout.")
    ] = False,
    no_feedforward: Annotated[
        bool,
        typer.Option(
            "--no-feedforward",
            help="Drop the feed-forward term f_d from the framework's force law; the force "
            "PID stays (for impedance control alone, see --baseline).",
        ),
    ] = False,
    baseline: Annotated[
        Baseline | None,
        typer.Option(
            "--baseline",
            help="Run the seed's Fig. 5 comparison instead of the framework: impedance "
            "control alone, f_d carried by the set point (x_d + K⁻¹ f_d), no force "
            "controller, the same skill and θ (simulation only).",
        ),
    ] = None,
    disturb: Annotated[
        list[str] | None,
        typer.Option(
            "--disturb", metavar="contact-loss@T", help="Pull the workpiece away at T [s]."
        ),
    ] = None,
    plot_format: Annotated[
        PlotFormat, typer.Option("--plot-format", help="The plot's format.")
    ] = PlotFormat.png,
) -> None:
    """Run a skill on the simulated Panda (or, with --backend franka, on a robot). Exit 0 when
    it met its success criterion, 3 when it ran but failed, 1 for invalid input."""
    from tactile_dsl.run import (
        RobotTarget,
        RunOptions,
        parse_disturbance,
        parse_task_pose,
        run_skill,
    )

    from .live import LiveProgress

    robot = None
    if backend is BackendChoice.franka:
        if robot_ip is None:
            raise TskillError("--backend franka needs --robot-ip (the robot's address)")
        robot = RobotTarget(
            robot_ip,
            task_pose=parse_task_pose(task_pose) if task_pose is not None else None,
            dynamics="libfranka" if dynamics is DynamicsChoice.libfranka else "pinocchio",
            wrench_sign=wrench_sign(franka_wrench),
        )
    elif dry_run or any(v is not None for v in (robot_ip, task_pose, dynamics, franka_wrench)):
        raise TskillError(
            "--robot-ip, --task-pose, --dynamics, --franka-wrench and --dry-run go with "
            "--backend franka"
        )
    if baseline is not None and no_feedforward:
        raise TskillError(
            "--baseline impedance has no force controller, so no feed-forward term to drop: "
            "give --baseline impedance or --no-feedforward, not both"
        )
    out_dir = out if out is not None else Path("runs") / file.stem
    options = RunOptions(
        overrides=set_ or [],
        out_dir=out_dir,
        seed=seed,
        plant=plant.value if plant is not None else None,
        control="impedance" if baseline is not None else "framework",
        feedforward=not no_feedforward,
        disturb_at=[parse_disturbance(d) for d in disturb or []],
        viewer=viewer,
        plot_format=plot_format.value,
        dry_run=dry_run,
        robot=robot,
    )
    console = Console(highlight=False, stderr=True)
    with LiveProgress(console) as live:
        result = run_skill(file, options, live.update)
    s = result.summary
    if json_:
        typer.echo(json.dumps(s.to_dict(), indent=2))
    else:
        Console(highlight=False).print(_summary_table(s, out_dir))
    for w in s.warnings:
        typer.echo(f"tskill: warning: {w}", err=True)
    if s.success is None:
        typer.echo(f"tskill: {s.reason}", err=True)  # ran to its end; judge the outcome
    elif not s.success:
        raise typer.Exit(EXIT_FAILED)
    if s.warnings:  # met its criterion (or ran to its end on a robot), but not cleanly
        raise typer.Exit(EXIT_WARNED)


def _tracking(s: RunSummary, t: ForceTracking | None) -> str:
    """P2's steady-state force tracking ``t`` (the measured force's or the true one's), or why
    there is none to show."""
    from tactile_dsl.run.tracking import RHO_TRACKING

    if t is None:
        return "no P2 long enough to judge (0.5 s settling, 0.1 s tail)"
    text = (
        f"error {t.error_rms_n:.2f} N RMS ({t.error_rms_percent:.1f} % of f_d "
        f"{t.desired_mean_n:.2f} N), mean {t.error_mean_n:+.2f} N over {t.window_s:.1f} s"
    )
    if t.rho_mean < RHO_TRACKING and s.control == "framework":
        text += f"; ρ_frc mean {t.rho_mean:.2f}: the force faded by design (eq. 16)"
    return text


def _summary_table(s: RunSummary, out_dir: Path) -> Table:
    b = s.backend
    table = Table(title=f"{s.skill} on {b['backend']} ({b.get('scene', '')})", show_header=False)
    table.add_column(style="bold")
    table.add_column()
    ok = (
        f"[red]failed[/red]: {escape(s.reason)}"
        if not s.success
        else "[yellow]success, with warnings[/yellow]"
        if s.warnings
        else "[green]success[/green]"
    )
    table.add_row("result", ok)
    table.add_row("control", _control(s))
    table.add_row("outcome", ", ".join(f"{k} = {v:.4g}" for k, v in s.outcome.items()))
    cf = s.contact_force_n
    over = (
        f" [yellow]({cf.steps_over_limit} step(s) above the contact-force limit)[/yellow]"
        if cf.steps_over_limit
        else ""
    )
    table.add_row(
        "contact force",
        f"P2 mean {cf.mean_apply:.2f} ± {cf.std_apply:.2f} N, max {cf.max:.2f} N{over}",
    )
    table.add_row("P2 force tracking", _tracking(s, s.force_tracking))
    if s.true_force_tracking is not None:  # the scene's true contact force, beside it
        table.add_row("P2 true force tracking", _tracking(s, s.true_force_tracking))
    table.add_row("contact losses / recoveries", f"{s.contact_losses} / {s.recoveries}")
    lim = s.limits
    table.add_row(
        "limits acted",
        f"torque {lim.torque_clipped_steps} steps, torque rate "
        f"{lim.torque_rate_clipped_steps} steps, max |τ|/τ_max {lim.max_torque_ratio:.2f}",
    )
    table.add_row("primitives run", str(len(s.phases)))
    table.add_row(
        "time",
        f"{s.sim_time_s:.1f} s simulated in {s.wall_time_s:.1f} s "
        f"(× {s.real_time_factor} real time)",
    )
    table.add_row("run directory", f"{out_dir}/ (summary.json, recording.tsrec, plot)")
    for w in s.warnings:
        table.add_row("[yellow]warning[/yellow]", escape(w))
    return table


def _control(s: RunSummary) -> str:
    if s.control == "impedance":
        return "impedance alone (the seed's Fig. 5 baseline: f_d in the set point, no force law)"
    return "framework" + ("" if s.feedforward else " without the feed-forward term (PID only)")


@guarded
def preflight(
    file: Annotated[Path, typer.Argument(help="Skill file.", show_default=False)],
    set_: RunSetOption = None,
    no_feedforward: Annotated[
        bool, typer.Option("--no-feedforward", help="As `tskill run --no-feedforward` will run.")
    ] = False,
    task_pose: TaskPoseOption = None,
    json_: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
) -> None:
    """Simulate the skill with these parameters, its workpiece at the task pose, under the
    realistic plant (the robot's imperfections) at seeds 1-5, and check it succeeds at every
    seed within every limit of the Panda (joint torques and torque rate, external joint torques
    and contact wrench below the reflex thresholds, joint limits and speeds, Cartesian speeds,
    the loop's compute time); each check is shown at the seed where its margin is least. Record
    a pass, which `tskill run --backend franka` requires. Exit 0 passed, 3 failed."""
    from tactile_dsl.run import parse_task_pose
    from tactile_dsl.run.preflight import PREFLIGHT_PLANT
    from tactile_dsl.run.preflight import preflight as run_preflight

    pose = parse_task_pose(task_pose) if task_pose is not None else None
    report = run_preflight(file, set_ or [], feedforward=not no_feedforward, task_pose=pose)
    if json_:
        typer.echo(json.dumps(report.as_dict(), indent=2))
    else:
        verdict = "passed" if report.passed else "FAILED"
        seeds = ", ".join(f"{r['seed']} {'ok' if r['passed'] else 'FAILED'}" for r in report.runs)
        table = Table(
            title=f"preflight of {file}: {verdict} (plant {PREFLIGHT_PLANT}, seeds {seeds})"
        )
        for col in ("check", "seed", "value", "limit", "margin", ""):
            table.add_column(col)
        machine = report.machine
        for c in [*report.checks, *machine.get("checks", [])]:
            table.add_row(
                c["check"],
                str(c.get("seed", "")),
                str(c.get("value", "")),
                str(c.get("limit", "")),
                f"{c['margin']} {c.get('unit', '')}" if "margin" in c else "",
                "ok" if c["ok"] else "EXCEEDED",
            )
        Console(highlight=False).print(table)
    if not report.machine_ok:
        typer.echo(
            f"tskill: this machine ({report.machine.get('host')}) ran the loop too slowly for a "
            "robot's 1 kHz cycle (the loop timing above): a verdict on the machine, not the "
            "skill; a robot run from this machine is refused until a preflight here passes it",
            err=True,
        )
    if not report.passed:
        raise typer.Exit(EXIT_FAILED)


def register(app: typer.Typer) -> None:
    app.command()(run)
    app.command()(preflight)
