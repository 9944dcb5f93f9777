"""``tskill record`` and ``tskill teach``: a demonstration recorded, and a skill taught from it."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from tactile_dsl.errors import TskillError
from tactile_dsl.scene_catalog import SCENE_NAMES
from tactile_dsl.teach.smoothing import DEFAULT_WINDOW_S

from .errors import guarded, warn
from .franka_options import FrankaWrench, wrench_sign

__all__ = ["register"]


@guarded
def record(
    scene: Annotated[str, typer.Option("--scene", help=f"The scene: {', '.join(SCENE_NAMES)}.")],
    operator: Annotated[
        str,
        typer.Option(
            "--operator",
            metavar="FILE",
            help="Scripted operator file (demos/*.operator.yaml); 'keyboard:FILE' for the "
            "keyboard in MuJoCo's viewer (needs a display), 'spacemouse:FILE' for a 3D mouse "
            "(pip install 'tskill[spacemouse]'), with FILE's tool, gains and scene.",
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
) -> None:
    """Record a teleoperated demonstration: the operator steers the impedance-controlled Panda
    with velocity commands (the seed's haptic joystick); the motion and the contact wrench are
    recorded as `tskill run` records them. An earlier recording in --out is moved aside to
    OUT.previous/."""
    import json

    from tactile_dsl.run import split_overrides
    from tactile_dsl.teach.record import record as record_session

    params, settings = split_overrides(set_ or [])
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
    )
    s = result.summary
    if json_:
        typer.echo(json.dumps(s.to_dict(), indent=2))
        return
    table = Table(title=f"demonstration in the {s.scene} scene", show_header=False)
    for key, value in s.outcome.items():
        table.add_row(key, f"{value:g}")
    f = s.contact_force_n
    table.add_row("contact force", f"{f['mean_in_contact']:.2f} N (max {f['max']:.1f})")
    table.add_row("duration", f"{s.sim_time_s:.3f} s (x{s.real_time_factor} real time)")
    table.add_row("recording", str(out))
    Console(highlight=False).print(table)


@guarded
def teach(
    recordings: Annotated[
        list[Path],
        typer.Argument(
            help="One or more demonstrations: directories written by `tskill run`/`tskill "
            "record`, recording files, exported CSVs, or ROS 2 bag directories (sqlite3 or "
            "MCAP; PoseStamped/WrenchStamped topics, or franka_ros2's robot state).",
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
    tool: Annotated[
        Path | None,
        typer.Option(
            "--tool",
            help="A skill or operator file whose tool (and gains and simulated scene, where it "
            "has them) the demonstration was made with: for a CSV or a bag, which name none.",
        ),
    ] = None,
    name: Annotated[
        str | None, typer.Option("--name", help="Skill name (default: the output file's stem).")
    ] = None,
    episode: Annotated[
        int | None,
        typer.Option(
            "--episode", min=1, help="Teach from this contact episode alone (default: all)."
        ),
    ] = None,
    smooth_s: Annotated[
        float,
        typer.Option(
            "--smooth",
            metavar="SECONDS",
            help="The motion's smoothing window (a cubic Savitzky–Golay filter) [s]; longer "
            "for a noisier recording.",
        ),
    ] = DEFAULT_WINDOW_S,
    pose_topic: Annotated[
        str | None,
        typer.Option(
            "--pose-topic",
            help="ROS 2 bag: geometry_msgs/msg/PoseStamped topic (default /tskill/tool_pose).",
        ),
    ] = None,
    wrench_topic: Annotated[
        str | None,
        typer.Option(
            "--wrench-topic",
            help="ROS 2 bag: geometry_msgs/msg/WrenchStamped topic (default /tskill/tool_wrench).",
        ),
    ] = None,
    state_topic: Annotated[
        str | None,
        typer.Option(
            "--state-topic",
            help="ROS 2 bag of franka_ros2: its franka_msgs/msg/FrankaRobotState topic (default: "
            "the one the bag has).",
        ),
    ] = None,
    task_pose: Annotated[
        str | None,
        typer.Option(
            "--task-pose",
            metavar="x,y,z,qw,qx,qy,qz",
            help="ROS 2 bag of franka_ros2: the workpiece's task frame in the robot's base frame "
            "[m, unit quaternion], as `tskill run --backend franka` is given it.",
        ),
    ] = None,
    franka_wrench: Annotated[
        FrankaWrench | None,
        typer.Option(
            "--franka-wrench",
            help="ROS 2 bag of franka_ros2: what its O_F_ext_hat_K is, the wrench the robot "
            "exerts (default, as robots report it) or the one applied to it (on-robot).",
        ),
    ] = None,
    report: Annotated[
        Path | None, typer.Option("--report", help="Write the fit's report into this directory.")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite OUTPUT.")] = False,
) -> None:
    """Teach a skill from demonstrations: segment each by contact into P1–P3 episodes, group
    similar episodes into a repeated block, fit each primitive's DMP and P2's force model from
    all of them, derive the transitions, limits and success criterion, and write a skill file
    that `tskill validate` accepts and `tskill run` executes.

    A fit that does not reproduce its demonstration (position RMSE above 1 mm, a weight above
    the bound, a rollout that leaves the workspace) is refused: exit 1, nothing written, with
    what was wrong and what to try.

    A damaged recording is read as far as it is good: what is damaged, and from which row (rows
    counted from 0, the first after the header), is a warning on stderr, and the exit code 0
    when a skill could be taught from the rest. Exit 1, nothing written, when nothing usable can
    be read (an unusable header, a pose or wrench column missing, no usable row) or what was
    read cannot be taught from (a gap where rows were skipped, values that are not finite)."""
    from tactile_dsl.run.options import parse_task_pose
    from tactile_dsl.teach.report import write_report
    from tactile_dsl.teach.sources import ReadOptions
    from tactile_dsl.teach.taught_file import teach_to_file
    from tactile_dsl.writing import check_directory

    if report is not None:
        check_directory(report)  # before the teaching, not after its fit
    result = teach_to_file(
        recordings,
        output,
        name=name,
        template=template,
        tool=tool,
        episode=None if episode is None else episode - 1,
        smooth_s=smooth_s,
        read=ReadOptions(
            pose_topic=pose_topic,
            wrench_topic=wrench_topic,
            warn=warn,
            state_topic=state_topic,
            task_pose=parse_task_pose(task_pose) if task_pose is not None else None,
            franka_wrench_sign=wrench_sign(franka_wrench),
        ),
        force=force,
    )
    if report is not None:
        try:
            write_report(result, report)
        except TskillError as exc:
            raise TskillError(f"{exc} (the skill file {output} was written)") from None
    for f in result.primitives:
        typer.echo(
            f"{f.id:>12} {f.kind:<18} {len(f.pieces):3d} segment(s), λ {f.duration:7.3f} s, "
            f"N {f.n_basis:2d}: RMSE {f.rmse_position_m * 1e3:.3f} mm, "
            f"{math.degrees(f.rmse_orientation_rad):.3f}°"
            + (f", {f.rmse_force_n:.2f} N" if f.force is not None else "")
            + f"; |ω| ≤ {f.max_weight:.3g}",
            err=True,
        )
    episodes = sum(len(t.segmentation.episodes) for t in result.taught)
    typer.echo(f"wrote {output} ({episodes} contact episode(s) found)", err=True)


def register(app: typer.Typer) -> None:
    app.command()(record)
    app.command()(teach)
