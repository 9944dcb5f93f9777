"""Writing a demonstration as a ROS 2 bag, for the tests of reading one: one PoseStamped and one
WrenchStamped per written sample, stamped ``start_time_ns + t`` with the same log time, in an
MCAP or sqlite3 bag directory (rosbag2 format version 9), the inverse of
:func:`tactile_dsl.teach.rosbag.read_bag`."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Literal

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.typesys.stores import ros2_humble as humble

from tactile_dsl.errors import TskillError
from tactile_dsl.teach.demonstration import Demonstration
from tactile_dsl.teach.rosbag import (
    DEFAULT_POSE_TOPIC,
    DEFAULT_WRENCH_TOPIC,
    NS,
    POSE_TYPE,
    WRENCH_TYPE,
    typestore,
)

__all__ = ["write_bag"]

BAG_VERSION: Literal[9] = 9  # rosbag2 metadata version written
Storage = Literal["mcap", "sqlite3"]
PLUGINS: dict[str, StoragePlugin] = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}

Time = humble.builtin_interfaces__msg__Time
Header = humble.std_msgs__msg__Header
Point = humble.geometry_msgs__msg__Point
Quaternion = humble.geometry_msgs__msg__Quaternion
Pose = humble.geometry_msgs__msg__Pose
PoseStamped = humble.geometry_msgs__msg__PoseStamped
Vector3 = humble.geometry_msgs__msg__Vector3
Wrench = humble.geometry_msgs__msg__Wrench
WrenchStamped = humble.geometry_msgs__msg__WrenchStamped


def _check_for_writing(demo: Demonstration, start_time_ns: int, stride: int) -> int:
    """The number of samples of ``demo``, or a TskillError saying why it cannot be written."""
    n = len(demo.t)
    if demo.t.shape != (n,) or n == 0:
        raise TskillError(f"{demo.source}: no samples to write (t has shape {demo.t.shape})")
    for name, width in (("position", 3), ("quaternion", 4), ("wrench", 6)):
        shape = getattr(demo, name).shape
        if shape != (n, width):
            raise TskillError(f"{demo.source}: {name} has shape {shape}, expected ({n}, {width})")
    if not np.isfinite(demo.t).all():
        raise TskillError(f"{demo.source}: the time is not finite (NaN or inf)")
    if stride < 1:
        raise TskillError(f"write_bag: the stride must be at least 1, not {stride}")
    first = start_time_ns + round(float(demo.t.min()) * NS)
    last = start_time_ns + round(float(demo.t.max()) * NS)
    if first < 0 or last >= 2**31 * NS:  # builtin_interfaces/Time.sec is an int32
        raise TskillError(
            f"write_bag: the stamps {first}–{last} ns are outside what a ROS 2 time holds "
            f"(0 to 2^31 s)"
        )
    return n


def write_bag(
    path: str | Path,
    demo: Demonstration,
    *,
    pose_topic: str = DEFAULT_POSE_TOPIC,
    wrench_topic: str = DEFAULT_WRENCH_TOPIC,
    storage: Storage = "mcap",
    frame_id: str = "task",
    stride: int = 1,
    start_time_ns: int = 1_700_000_000_000_000_000,
) -> Path:
    """Write ``demo`` as a new ROS 2 bag directory at ``path`` (never over an existing one): every
    ``stride``-th sample as a PoseStamped on ``pose_topic`` and a WrenchStamped on
    ``wrench_topic``, stamped (header and log time) ``start_time_ns + t``. Return the path."""
    p = Path(path)
    if storage not in PLUGINS:
        raise TskillError(
            f"write_bag: unknown bag storage {storage!r} (valid: {', '.join(sorted(PLUGINS))})"
        )
    if pose_topic == wrench_topic:
        raise TskillError(f"write_bag: the pose and the wrench need two topics, not {pose_topic}")
    if p.exists() or p.is_symlink():
        raise TskillError(f"{p}: already exists; a bag is never written over anything")
    n = _check_for_writing(demo, start_time_ns, stride)
    idx = np.arange(0, n, stride)
    stamps = (start_time_ns + np.round(demo.t[idx] * NS).astype(np.int64)).tolist()
    poses = np.column_stack((demo.position[idx], demo.quaternion[idx])).tolist()
    wrenches = demo.wrench[idx].tolist()

    store = typestore()
    created = False  # the directory is ours to remove if writing fails
    try:
        with Writer(p, version=BAG_VERSION, storage_plugin=PLUGINS[storage]) as writer:
            created = True
            pose_conn = writer.add_connection(pose_topic, POSE_TYPE, typestore=store)
            wrench_conn = writer.add_connection(wrench_topic, WRENCH_TYPE, typestore=store)
            for ns, (x, y, z, qw, qx, qy, qz), (fx, fy, fz, mx, my, mz) in zip(
                stamps, poses, wrenches, strict=True
            ):
                header = Header(stamp=Time(sec=ns // NS, nanosec=ns % NS), frame_id=frame_id)
                pose_msg = PoseStamped(
                    header=header,
                    pose=Pose(
                        position=Point(x=x, y=y, z=z),
                        orientation=Quaternion(x=qx, y=qy, z=qz, w=qw),
                    ),
                )
                wrench_msg = WrenchStamped(
                    header=header,
                    wrench=Wrench(
                        force=Vector3(x=fx, y=fy, z=fz), torque=Vector3(x=mx, y=my, z=mz)
                    ),
                )
                writer.write(pose_conn, ns, store.serialize_cdr(pose_msg, POSE_TYPE))
                writer.write(wrench_conn, ns, store.serialize_cdr(wrench_msg, WRENCH_TYPE))
    except BaseException as err:
        if created:
            shutil.rmtree(p, ignore_errors=True)
        if isinstance(err, WriterError | OSError):  # the path appeared meanwhile, a disk error
            raise TskillError(f"{p}: cannot write the bag: {err}") from None
        raise
    return p
