"""Where a demonstration comes from (:func:`load_demonstration`), one :class:`InputFormat` each
in :data:`FORMATS`:

- a directory written by ``tskill run`` or ``tskill record`` (its ``recording.tsrec``), or the
  recording file itself;
- the CSV of ``tskill export`` (its columns ``t,x,y,z,qw,qx,qy,qz,fx,fy,fz,mx,my,mz``, any more
  ignored);
- a ROS 2 bag directory (sqlite3 or MCAP) of franka_ros2's robot state, through
  :mod:`tactile_dsl.teach.franka_bag` (the task frame's pose in the robot's base frame given);
- any other ROS 2 bag: its PoseStamped and WrenchStamped topics, through
  :mod:`tactile_dsl.teach.rosbag`.

Each is checked (:func:`~tactile_dsl.teach.demonstration.check_demonstration`), made
sign-continuous and brought onto a uniform time base.
"""

from __future__ import annotations

import csv
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ..compiled import FloatArray
from ..geometry import quat_sign_continuous
from ..recording import RECORDING_NAME
from ..recording_reader import read_recording
from ..scene_catalog import SCENE_METRICS
from .demonstration import Demonstration, DemonstrationError, check_demonstration

__all__ = ["CSV_NEEDED", "FORMATS", "InputFormat", "ReadOptions", "load_demonstration"]

CSV_NEEDED = ("t", "x", "y", "z", "qw", "qx", "qy", "qz", "fx", "fy", "fz", "mx", "my", "mz")


def _from_recording(path: Path, warn: Callable[[str], None]) -> Demonstration:
    """The demonstration in a recording file: its :data:`CSV_NEEDED` columns, from the rows
    that read back good (each damage found passed to ``warn``, as one line)."""
    rec = read_recording(path, needs=CSV_NEEDED, min_rows=1)
    for damage in rec.damage:
        warn(damage.format())
    cols = rec.columns
    data = rec.data
    idx = [cols.index(c) for c in CSV_NEEDED]
    block = data[:, idx]
    t = block[:, 0] - block[0, 0]
    head = rec.header
    meta: dict[str, Any] = {
        k: head[k]
        for k in ("skill", "skill_file", "task_frame", "operator", "gains", "settings")
        if k in head
    }
    scene = head.get("scene")
    if isinstance(scene, str) and scene in SCENE_METRICS and f"task.{SCENE_METRICS[scene]}" in cols:
        metric = SCENE_METRICS[scene]
        meta["final_metric"] = (metric, float(data[-1, cols.index(f"task.{metric}")]))
    return Demonstration(
        source=str(rec.path),
        t=t,
        position=block[:, 1:4].copy(),
        quaternion=block[:, 4:8].copy(),
        wrench=block[:, 8:14].copy(),
        scene=scene,
        tool=head.get("tool"),
        meta=meta,
    )


def _from_csv(path: Path) -> Demonstration:
    try:
        with open(path, encoding="utf-8", newline="") as f:
            reader = csv.reader(f)
            try:
                names = [c.strip() for c in next(reader)]
            except StopIteration:
                raise DemonstrationError(f"{path}: the CSV is empty") from None
            missing = [c for c in CSV_NEEDED if c not in names]
            if missing:
                raise DemonstrationError(
                    f"{path}:1: the CSV lacks the column(s) {', '.join(missing)} (a demonstration "
                    f"needs {','.join(CSV_NEEDED)}; found {','.join(names)})"
                )
            idx = [names.index(c) for c in CSV_NEEDED]
            rows: list[list[float]] = []
            for line_no, row in enumerate(reader, start=2):
                if not row:
                    continue
                try:
                    rows.append([float(row[i]) for i in idx])
                except (ValueError, IndexError):
                    raise DemonstrationError(
                        f"{path}:{line_no}: not a number in the columns "
                        f"{','.join(CSV_NEEDED)}: {','.join(row)[:80]}"
                    ) from None
    except UnicodeDecodeError:
        raise DemonstrationError(f"{path}: not a text CSV file") from None
    if not rows:
        raise DemonstrationError(f"{path}: the CSV has a header but no samples")
    block = np.array(rows)
    return Demonstration(
        source=str(path),
        t=block[:, 0] - block[0, 0],
        position=block[:, 1:4],
        quaternion=block[:, 4:8],
        wrench=block[:, 8:14],
    )


def _ignore(message: str) -> None:
    pass


@dataclass(frozen=True)
class ReadOptions:
    """What a reader may need besides the path: a bag's topics (None: the defaults), where a
    warning goes (a damage read around, one line), and for a robot's own frames (franka_ros2)
    the task frame in its base frame (x, y, z [m], qw, qx, qy, qz), the tool tip in its flange
    frame ([m]; None: its end effector is the tip) and the sign of its wrench (+1: the wrench
    it exerts)."""

    pose_topic: str | None = None
    wrench_topic: str | None = None
    warn: Callable[[str], None] = _ignore
    state_topic: str | None = None
    task_pose: tuple[float, ...] | None = None
    tip_position: tuple[float, float, float] | None = None
    tip_orientation: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    franka_wrench_sign: float = 1.0


class InputFormat(ABC):
    """A kind of demonstration file: which paths it reads, and how."""

    name: ClassVar[str]

    @abstractmethod
    def claims(self, path: Path, options: ReadOptions) -> bool:
        """Whether ``path`` (which exists) is of this format, read with ``options``."""

    @abstractmethod
    def read(self, path: Path, options: ReadOptions) -> Demonstration:
        """The demonstration in ``path``, unchecked (raises DemonstrationError)."""


class RunDirectoryFormat(InputFormat):
    """A directory written by ``tskill run`` or ``tskill record``: its ``recording.tsrec``."""

    name = "run directory"

    def claims(self, path: Path, options: ReadOptions) -> bool:
        return path.is_dir() and (path / RECORDING_NAME).exists()

    def read(self, path: Path, options: ReadOptions) -> Demonstration:
        return _from_recording(path / RECORDING_NAME, options.warn)


def _is_bag(path: Path) -> bool:
    return (path.is_dir() and (path / "metadata.yaml").exists()) or path.suffix in (".mcap", ".db3")


class FrankaStateBagFormat(InputFormat):
    """A ROS 2 bag with franka_ros2's robot state (:mod:`tactile_dsl.teach.franka_bag`): a bag
    with a ``franka_msgs/msg/FrankaRobotState`` topic, or the one named, when no pose or wrench
    topic is."""

    name = "franka_ros2 bag"

    def claims(self, path: Path, options: ReadOptions) -> bool:
        if not _is_bag(path) or options.pose_topic or options.wrench_topic:
            return False
        if options.state_topic is not None:
            return True
        # rosbags is loaded only for a bag: importing it takes a noticeable part of a second
        from .franka_bag import state_topics
        from .rosbag import bag_topics

        try:
            return bool(state_topics(bag_topics(path)))
        except DemonstrationError:
            return False  # the bag reader says what is wrong with it

    def read(self, path: Path, options: ReadOptions) -> Demonstration:
        from .franka_bag import FrankaFrames, read_franka_bag, state_topics
        from .rosbag import bag_topics

        topic = options.state_topic
        if topic is None:
            found = state_topics(bag_topics(path))
            if len(found) > 1:
                raise DemonstrationError(
                    f"{path}: {len(found)} topics carry franka_ros2's robot state "
                    f"({', '.join(found)}); name one with --state-topic"
                )
            topic = found[0]
        if options.task_pose is None:
            raise DemonstrationError(
                f"{path}: franka_ros2's robot state is in the robot's base frame: give the task "
                "frame's pose in it, --task-pose x,y,z,qw,qx,qy,qz (as `tskill run --backend "
                "franka` is given it)"
            )
        frames = FrankaFrames(
            options.task_pose,
            options.tip_position,
            options.tip_orientation,
            options.franka_wrench_sign,
        )
        return read_franka_bag(path, frames, state_topic=topic, warn=options.warn)


class RosBagFormat(InputFormat):
    """A ROS 2 bag (a directory with ``metadata.yaml``, or an ``.mcap``/``.db3`` file) with a
    PoseStamped and a WrenchStamped topic (:mod:`tactile_dsl.teach.rosbag`)."""

    name = "ROS 2 bag"

    def claims(self, path: Path, options: ReadOptions) -> bool:
        return _is_bag(path)

    def read(self, path: Path, options: ReadOptions) -> Demonstration:
        # rosbags is loaded only for a bag: importing it takes a noticeable part of a second
        from .rosbag import DEFAULT_POSE_TOPIC, DEFAULT_WRENCH_TOPIC, read_bag

        return read_bag(
            path,
            pose_topic=options.pose_topic or DEFAULT_POSE_TOPIC,
            wrench_topic=options.wrench_topic or DEFAULT_WRENCH_TOPIC,
        )


class CsvFormat(InputFormat):
    """The CSV of ``tskill export`` (:data:`CSV_NEEDED` columns, any more ignored)."""

    name = "CSV"

    def claims(self, path: Path, options: ReadOptions) -> bool:
        return path.is_file() and path.suffix == ".csv"

    def read(self, path: Path, options: ReadOptions) -> Demonstration:
        return _from_csv(path)


class RecordingFileFormat(InputFormat):
    """A recording file itself (``.tsrec``, or any other file: its header says whether it is
    one)."""

    name = "recording"

    def claims(self, path: Path, options: ReadOptions) -> bool:
        return path.is_file()

    def read(self, path: Path, options: ReadOptions) -> Demonstration:
        return _from_recording(path, options.warn)


FORMATS: tuple[InputFormat, ...] = (
    RunDirectoryFormat(),
    FrankaStateBagFormat(),
    RosBagFormat(),
    CsvFormat(),
    RecordingFileFormat(),
)
"""The formats a demonstration is read from, asked in this order (the first that claims a path
reads it): a new format is a class here and its place in this tuple."""


def load_demonstration(path: str | Path, options: ReadOptions | None = None) -> Demonstration:
    """Read and check a demonstration from a run/record directory, a ``.tsrec`` file, an
    exported CSV or a ROS 2 bag directory (see the module docstring); what was found damaged
    and read around goes to ``options.warn``, one line each, as it is found."""
    p = Path(path)
    opts = options or ReadOptions()
    if not p.exists():
        raise DemonstrationError(f"{p}: no such file or directory")
    reader = next((f for f in FORMATS if f.claims(p, opts)), None)
    if reader is None:
        raise DemonstrationError(
            f"{p}: neither a run directory (no {RECORDING_NAME}) nor a ROS 2 bag (no metadata.yaml)"
        )
    demo = check_demonstration(reader.read(p, opts))
    return _uniform(
        Demonstration(
            demo.source,
            demo.t,
            demo.position,
            quat_sign_continuous(demo.quaternion),
            demo.wrench,
            demo.scene,
            demo.tool,
            demo.meta,
        )
    )


def _uniform(demo: Demonstration) -> Demonstration:
    """The demonstration on a uniform time base at its median sample period (linear
    interpolation; normalised for the quaternions, which are sign-continuous); as it is when it
    already is uniform to 1 µs."""
    dt = demo.dt
    t = demo.t
    if np.all(np.abs(np.diff(t) - dt) <= 1e-6):
        return demo
    n = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    grid = t[0] + dt * np.arange(n)

    def interp(a: FloatArray) -> FloatArray:
        out: FloatArray = np.column_stack([np.interp(grid, t, a[:, k]) for k in range(a.shape[1])])
        return out

    q = interp(demo.quaternion)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return Demonstration(
        demo.source,
        grid - grid[0],
        interp(demo.position),
        q,
        interp(demo.wrench),
        demo.scene,
        demo.tool,
        {**demo.meta, "resampled_from_irregular": True},
    )
