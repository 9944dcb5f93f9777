"""Bags of a Panda taught through franka_ros2 (tactile_dsl.teach.franka_bag): its robot-state
message written with rosbags (tests/teach/franka_bags.py, the frames by pinocchio) reads back as
the demonstration it was made from, in both storages, with and without the bag's own message
definitions and with either sign of O_F_ext_hat_K; `tskill teach` from such a bag teaches the
skill the recording teaches, and it runs; what cannot be taught from is refused with the bag's
name and what to give."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2 import Reader, Writer
from tactile_dsl.cli.app import app
from typer.testing import CliRunner

from tactile_dsl.language.compiler import check_skill
from tactile_dsl.run import RunOptions, run_skill
from tactile_dsl.teach.demonstration import Demonstration, DemonstrationError
from tactile_dsl.teach.franka_bag import STATE_TYPE, FrankaFrames, franka_typestore, read_franka_bag
from tactile_dsl.teach.record import record
from tactile_dsl.teach.rosbag import typestore
from tactile_dsl.teach.sources import ReadOptions, load_demonstration
from tactile_dsl.teach.teach import teach

from ..conftest import ROOT
from .franka_bags import write_franka_bag

DEMOS = ROOT / "demos"
LEVER_TOOL = DEMOS / "lever.operator.yaml"
TIP = (0.0, 0.0, 0.18, 1.0, 0.0, 0.0, 0.0)  # the lever hook's tip in the flange frame
K_OFFSET = (0.01, -0.02, 0.05, 1.0, 0.0, 0.0, 0.0)  # a stiffness frame away from the tip
POSITION_TOL_M = 1e-9  # a round trip through the robot's frames: float64 arithmetic only
QUAT_TOL = 1e-9
WRENCH_TOL = 1e-9  # [N, Nm]


@pytest.fixture(scope="module")
def lever_demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demo-lever")
    record(DEMOS / "lever.operator.yaml", out)
    return out


@pytest.fixture(scope="module")
def demo(lever_demo: Path) -> Demonstration:
    return load_demonstration(lever_demo)


def _task_pose(d: Demonstration) -> tuple[float, ...]:
    """The scene's task frame in the world, where the simulated Panda's base is: 90° about z."""
    frame = d.meta["task_frame"]
    return (*frame["position"], *frame["quaternion"])


def _text(pose: tuple[float, ...]) -> str:
    return ",".join(repr(float(v)) for v in pose)


def _assert_same(read: Demonstration, d: Demonstration, wrench_sign: float = 1.0) -> None:
    assert len(read.t) == len(d.t)
    np.testing.assert_allclose(read.t, d.t, atol=1e-9)
    np.testing.assert_allclose(read.position, d.position, atol=POSITION_TOL_M)
    dots = np.abs(np.einsum("ij,ij->i", read.quaternion, d.quaternion))
    np.testing.assert_allclose(dots, 1.0, atol=QUAT_TOL)
    np.testing.assert_allclose(read.wrench, wrench_sign * d.wrench, atol=WRENCH_TOL)


@pytest.mark.parametrize(("storage", "definitions"), [("mcap", True), ("sqlite3", False)])
def test_a_franka_bag_reads_back_as_its_demonstration(
    demo: Demonstration, tmp_path: Path, storage: str, definitions: bool
) -> None:
    """The tip's pose and wrench in the task frame, to float64 rounding, through O_T_EE with the
    Franka Hand's F_T_EE and O_F_ext_hat_K about a stiffness frame 5 cm from the tip; a sqlite3
    bag without definitions (Humble's) is decoded by the cited ones."""
    bag = write_franka_bag(
        tmp_path / "bag",
        demo,
        task_pose=_task_pose(demo),
        tip=TIP,
        ee_t_k=K_OFFSET,
        storage=storage,  # type: ignore[arg-type]
        definitions=definitions,
    )
    with AnyReader([bag]) if definitions else _no_definitions(bag) as reader:
        formats = {c.msgdef.format for c in reader.connections}
    assert formats == (
        {MessageDefinitionFormat.MSG} if definitions else {MessageDefinitionFormat.NONE}
    )
    read = load_demonstration(bag, ReadOptions(task_pose=_task_pose(demo), tip_position=TIP[:3]))
    _assert_same(read, demo)
    assert read.meta["state_messages"] == len(demo.t)


def _no_definitions(bag: Path) -> AnyReader:
    """A reader of a bag that carries no definitions (it needs a default typestore to open)."""
    return AnyReader([bag], default_typestore=typestore())


def test_the_sign_of_o_f_ext_hat_k(demo: Demonstration, tmp_path: Path) -> None:
    """A robot that reports the wrench applied to it, read with that sign, gives the same
    demonstration; read as the wrench exerted, the wrench comes out negated (force and torque
    about the tip alike)."""
    bag = write_franka_bag(
        tmp_path / "bag",
        demo,
        task_pose=_task_pose(demo),
        tip=TIP,
        ee_t_k=K_OFFSET,
        wrench_sign=-1.0,
    )
    frames = FrankaFrames(_task_pose(demo), TIP[:3])
    on_robot = FrankaFrames(_task_pose(demo), TIP[:3], wrench_sign=-1.0)
    _assert_same(read_franka_bag(bag, on_robot), demo)
    _assert_same(read_franka_bag(bag, frames), demo, wrench_sign=-1.0)


def test_teaching_from_a_franka_bag_gives_the_recordings_skill(
    lever_demo: Path, demo: Demonstration, tmp_path: Path
) -> None:
    """`tskill teach BAG --tool FILE --task-pose ...`: the skill the recording teaches (goals to
    1 µm, the same durations), valid, and its run opens the lid as the demonstration did."""
    bag = write_franka_bag(tmp_path / "bag", demo, task_pose=_task_pose(demo), tip=TIP)
    out = tmp_path / "lever_from_franka.yaml"
    result = CliRunner().invoke(
        app,
        [
            "teach",
            str(bag),
            "-o",
            str(out),
            "--tool",
            str(LEVER_TOOL),
            "--task-pose",
            _text(_task_pose(demo)),
        ],
    )
    assert result.exit_code == 0, result.output
    assert check_skill(out).ok
    from_rec = teach(lever_demo)
    from_bag = teach(bag, tool=LEVER_TOOL, read=ReadOptions(task_pose=_task_pose(demo)))
    assert [p.kind for p in from_bag.primitives] == [p.kind for p in from_rec.primitives]
    for a, b in zip(from_bag.primitives, from_rec.primitives, strict=True):
        assert a.duration == pytest.approx(b.duration, abs=1e-9)
        np.testing.assert_allclose(a.goal_position, b.goal_position, atol=1e-6)
        np.testing.assert_allclose(
            np.abs(np.dot(a.goal_quaternion, b.goal_quaternion)), 1.0, atol=1e-9
        )
    s = run_skill(out, RunOptions(out_dir=tmp_path / "run")).summary.to_dict()
    assert s["success"], s["reason"]
    assert s["ground_truth"]["agrees"], s["ground_truth"]  # the scene's check: the lid is open


def test_a_franka_bag_needs_the_task_pose(demo: Demonstration, tmp_path: Path) -> None:
    bag = write_franka_bag(tmp_path / "bag", demo, task_pose=_task_pose(demo), tip=TIP)
    out = tmp_path / "x.yaml"
    result = CliRunner().invoke(app, ["teach", str(bag), "-o", str(out), "--tool", str(LEVER_TOOL)])
    assert result.exit_code == 1
    assert str(bag) in result.output and "--task-pose" in result.output
    assert "Traceback" not in result.output
    assert not out.exists()


def test_task_pose_without_a_robot_recording_is_refused(lever_demo: Path, tmp_path: Path) -> None:
    out = tmp_path / "x.yaml"
    result = CliRunner().invoke(
        app, ["teach", str(lever_demo), "-o", str(out), "--task-pose", "0.5,0,0.2,1,0,0,0"]
    )
    assert result.exit_code == 1
    assert "--task-pose" in result.output and "none of the recordings" in result.output
    assert not out.exists()


def test_two_state_topics_need_a_choice(demo: Demonstration, tmp_path: Path) -> None:
    """Two robots' states in one bag: the reader asks which, and reads the one named."""
    first = write_franka_bag(tmp_path / "a", demo, task_pose=_task_pose(demo), tip=TIP)
    second = write_franka_bag(
        tmp_path / "b", demo, task_pose=_task_pose(demo), tip=TIP, topic="/right/robot_state"
    )
    merged = tmp_path / "both"
    merged.mkdir()
    store = franka_typestore()
    with Writer(merged / "bag", version=9) as writer:
        for src in (first, second):
            with Reader(src) as reader:
                conn = writer.add_connection(
                    reader.connections[0].topic, STATE_TYPE, typestore=store
                )
                for _, ns, raw in reader.messages():
                    writer.write(conn, ns, raw)
    bag = merged / "bag"
    with pytest.raises(DemonstrationError, match="--state-topic"):
        load_demonstration(bag, ReadOptions(task_pose=_task_pose(demo), tip_position=TIP[:3]))
    read = load_demonstration(
        bag,
        ReadOptions(
            task_pose=_task_pose(demo), tip_position=TIP[:3], state_topic="/right/robot_state"
        ),
    )
    _assert_same(read, demo)
    shutil.rmtree(merged)


def test_a_stopped_robot_is_warned_of(demo: Demonstration, tmp_path: Path) -> None:
    """Samples in reflex mode are named by their time in a warning."""
    modes = np.full(len(demo.t), 2)
    modes[5000:5200] = 4
    bag = write_franka_bag(
        tmp_path / "bag", demo, task_pose=_task_pose(demo), tip=TIP, robot_mode=modes
    )
    lines: list[str] = []
    load_demonstration(
        bag, ReadOptions(task_pose=_task_pose(demo), tip_position=TIP[:3], warn=lines.append)
    )
    assert len(lines) == 1
    assert f"reflex at {demo.t[5000]:.3f}–{demo.t[5199]:.3f} s" in lines[0]
