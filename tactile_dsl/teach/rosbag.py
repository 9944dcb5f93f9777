"""Demonstrations in ROS 2 bags, read (:func:`read_bag`) with ``rosbags``, without ROS.

What a bag must hold, on two topics (the defaults :data:`DEFAULT_POSE_TOPIC` and
:data:`DEFAULT_WRENCH_TOPIC`, or any others named):

- ``geometry_msgs/msg/PoseStamped``: the pose of the tool tip in the task frame (position [m],
  orientation as a unit quaternion). Its ``header.frame_id`` is kept as ``meta["frame_id"]``.
- ``geometry_msgs/msg/WrenchStamped``: the wrench the tool exerts *on the workpiece*, in the task
  frame, the torque taken about the tool tip [N, Nm]. This is the sign of a desired force: pressing
  down on a workpiece is −z. (A force/torque sensor measures the opposite, the workpiece on the
  tool, usually in its own frame and about its own origin: convert before recording.)

Nothing is transformed here: frames are not looked up (there is no tf), the wrench is not negated
or shifted. The two topics are expected to be in the same frame already.

Time. A message's time is its ``header.stamp`` (sec + nanosec). A topic whose stamps are all zero
(a publisher that never set them) is timed by the bag's log time (when the recorder received the
message) instead; the other topic keeps its stamps. Messages are sorted by time and a repeated
stamp is kept once (the first message logged with it).

Resampling. Both topics are brought onto one uniform time base of ``rate_hz`` (1 kHz unless
told) spanning the overlap of their time ranges, starting at t = 0 at the later of the two first
stamps. Position and wrench are interpolated linearly; the orientation by slerp between the two
neighbouring samples (after choosing their signs to agree), so that every output quaternion
(w, x, y, z) has unit norm and the sequence is sign-continuous. Nothing is extrapolated: samples
outside the overlap are dropped.

Everything that makes a bag unusable (not a bag, corrupt, a topic missing or of another type, too
few messages, no overlap) is a :class:`~tactile_dsl.teach.demonstration.DemonstrationError` that
names the bag.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
import numpy.typing as npt
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore
from rosbags.typesys.stores import ros2_humble as humble

from ..compiled import FloatArray
from ..geometry import quat_sign_continuous, quat_slerp
from ..panda_limits import CONTROL_RATE_HZ
from .demonstration import GAP_FACTOR, Demonstration, DemonstrationError

__all__ = [
    "DEFAULT_POSE_TOPIC",
    "DEFAULT_RATE_HZ",
    "DEFAULT_WRENCH_TOPIC",
    "POSE_TYPE",
    "WRENCH_TYPE",
    "RowReader",
    "Series",
    "bag_topics",
    "interp_rows",
    "read_bag",
    "read_messages",
    "timed_series",
    "typestore",
    "unit_continuous",
]

DEFAULT_POSE_TOPIC = "/tskill/tool_pose"
DEFAULT_WRENCH_TOPIC = "/tskill/tool_wrench"
DEFAULT_RATE_HZ = CONTROL_RATE_HZ  # the time base a bag is resampled onto [Hz]
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"
NS = 1_000_000_000  # nanoseconds per second
MIN_QUATERNION_NORM = 1e-6  # below this an orientation is not a rotation at all

# the message classes (the typestore's own, so that mypy knows their fields)
Header = humble.std_msgs__msg__Header
PoseStamped = humble.geometry_msgs__msg__PoseStamped
WrenchStamped = humble.geometry_msgs__msg__WrenchStamped

IntArray = npt.NDArray[np.int64]


def typestore() -> Typestore:
    """The ROS 2 Humble message definitions bags are read with."""
    return get_typestore(Stores.ROS2_HUMBLE)


@dataclass(frozen=True)
class Series:
    """One topic's samples, sorted by time, one per stamp."""

    stamp_ns: IntArray  # (n,) [ns], strictly increasing
    values: FloatArray  # (n, k)
    frame_id: str  # of the first message
    count: int  # messages in the bag on the topic (before duplicates are dropped)


# --- reading -----------------------------------------------------------------------------------


def _bag_path(p: Path) -> Path:
    """The path to hand to the reader, or a DemonstrationError saying why ``p`` is no bag."""
    if not p.exists():
        raise DemonstrationError(f"{p}: no such file or directory")
    if p.is_dir():
        if not (p / "metadata.yaml").is_file():
            raise DemonstrationError(f"{p}: not a ROS 2 bag directory (it has no metadata.yaml)")
        return p
    if p.suffix not in (".mcap", ".db3"):
        raise DemonstrationError(
            f"{p}: not a ROS 2 bag (expected a bag directory with a metadata.yaml, or its .mcap "
            "or .db3 file)"
        )
    return p


def _describe_topics(topics: dict[str, set[str]]) -> str:
    if not topics:
        return "it has no topics"
    return "it has " + ", ".join(
        f"{name} ({' or '.join(sorted(types))})" for name, types in sorted(topics.items())
    )


def _check_topics(
    src: Path, topics: dict[str, set[str]], wanted: tuple[tuple[str, str, str], ...]
) -> None:
    """``wanted``: (topic, expected type, what it is) each."""
    missing = [topic for topic, _, _ in wanted if topic not in topics]
    if missing:
        names = " nor ".join(f"'{m}'" for m in missing)
        raise DemonstrationError(f"{src}: no topic {names} in the bag; {_describe_topics(topics)}")
    for topic, expected, what in wanted:
        found = topics[topic]
        if found != {expected}:
            raise DemonstrationError(
                f"{src}: the topic '{topic}' carries {' and '.join(sorted(found))}, expected "
                f"{expected} ({what})"
            )


def bag_topics(path: Path) -> dict[str, set[str]]:
    """The topics of a bag and their message types (a DemonstrationError if it is no bag, or
    cannot be opened)."""
    bag = _bag_path(path)
    try:
        with AnyReader([bag], default_typestore=typestore()) as reader:
            topics: dict[str, set[str]] = {}
            for conn in reader.connections:
                topics.setdefault(conn.topic, set()).add(conn.msgtype)
    except Exception as err:  # rosbags' own errors, and its parsers' on a corrupt file
        detail = str(err) or type(err).__name__
        raise DemonstrationError(
            f"{path}: cannot read the bag (corrupt or unreadable): {detail}"
        ) from None
    return topics


def read_messages(
    src: Path,
    wanted: tuple[tuple[str, str, str], ...],
    store: Typestore | None = None,
) -> dict[str, list[tuple[int, object]]]:
    """(log time [ns], deserialised message) of each ``wanted`` topic, in log order, from the
    bag at ``src``. ``wanted``: (topic, expected type, what it is) each; ``store``: the
    definitions of a bag that carries none (default: ROS 2 Humble's)."""
    bag = _bag_path(src)
    out: dict[str, list[tuple[int, object]]] = {topic: [] for topic, _, _ in wanted}
    try:
        with AnyReader([bag], default_typestore=store or typestore()) as reader:
            topics: dict[str, set[str]] = {}
            for conn in reader.connections:
                topics.setdefault(conn.topic, set()).add(conn.msgtype)
            _check_topics(src, topics, wanted)
            conns = [c for c in reader.connections if c.topic in out]
            for conn, log_ns, raw in reader.messages(connections=conns):
                out[conn.topic].append((log_ns, reader.deserialize(raw, conn.msgtype)))
    except DemonstrationError:
        raise
    except Exception as err:
        # rosbags raises its own ReaderError/AnyReaderError for what it recognises as broken, and
        # whatever its parsers hit otherwise (OverflowError, struct.error, sqlite3 errors, ...) on
        # a corrupt file, or on a message that does not decode as its definition: the block above
        # does nothing but read the bag.
        detail = str(err) or type(err).__name__
        raise DemonstrationError(
            f"{src}: cannot read the bag (corrupt or unreadable): {detail}"
        ) from None
    return out


def _stamp_ns(header: Header) -> int:
    return int(header.stamp.sec) * NS + int(header.stamp.nanosec)


def _pose_rows(items: list[tuple[int, object]]) -> tuple[list[int], list[tuple[float, ...]]]:
    stamps: list[int] = []
    rows: list[tuple[float, ...]] = []
    for _, m in items:
        p = cast(PoseStamped, m)
        pos, ori = p.pose.position, p.pose.orientation
        stamps.append(_stamp_ns(p.header))
        rows.append((pos.x, pos.y, pos.z, ori.w, ori.x, ori.y, ori.z))
    return stamps, rows


def _wrench_rows(items: list[tuple[int, object]]) -> tuple[list[int], list[tuple[float, ...]]]:
    stamps: list[int] = []
    rows: list[tuple[float, ...]] = []
    for _, m in items:
        w = cast(WrenchStamped, m)
        f, tq = w.wrench.force, w.wrench.torque
        stamps.append(_stamp_ns(w.header))
        rows.append((f.x, f.y, f.z, tq.x, tq.y, tq.z))
    return stamps, rows


RowReader = Callable[[list[tuple[int, object]]], tuple[list[int], list[tuple[float, ...]]]]
"""A topic's messages -> (their header stamps [ns], one row of values each)."""


def timed_series(
    src: Path, topic: str, what: str, items: list[tuple[int, object]], rows_of: RowReader
) -> Series:
    """The samples of one topic: times (header stamps, or log times when the stamps are all zero)
    and the values ``rows_of`` takes from each message, sorted, a repeated stamp kept once."""
    count = len(items)
    if count < 2:
        raise DemonstrationError(
            f"{src}: the topic '{topic}' ({what}) has {count} message(s); at least 2 are needed"
        )
    try:
        stamps, rows = rows_of(items)
        frame_id = str(cast(PoseStamped | WrenchStamped, items[0][1]).header.frame_id)
    except AttributeError as err:  # a bag's own definition of the type, without the field
        raise DemonstrationError(
            f"{src}: the messages on '{topic}' lack a field of the standard definition: {err}"
        ) from None
    stamp_ns = np.array(stamps, dtype=np.int64)
    if not stamp_ns.any():
        stamp_ns = np.array([t for t, _ in items], dtype=np.int64)
    values = np.array(rows, dtype=np.float64)
    order = np.argsort(stamp_ns, kind="stable")
    stamp_ns, values = stamp_ns[order], values[order]
    keep = np.concatenate(([True], np.diff(stamp_ns) > 0))
    stamp_ns, values = stamp_ns[keep], values[keep]
    if len(stamp_ns) < 2:
        raise DemonstrationError(
            f"{src}: the {count} messages on '{topic}' ({what}) all have the same time stamp; at "
            "least 2 distinct times are needed"
        )
    # a hole in a topic is a hole in the demonstration: resampling must not paper over it
    steps = np.diff(stamp_ns)
    typical = float(np.median(steps))
    holes = steps > GAP_FACTOR * typical
    if holes.any():
        i = int(np.argmax(holes))
        at = (stamp_ns[i] - stamp_ns[0]) / NS
        raise DemonstrationError(
            f"{src}: a gap of {steps[i] / NS:.4f} s on '{topic}' at t = {at:.3f} s (its messages "
            f"are {typical / NS:.4f} s apart elsewhere; {int(holes.sum())} gap(s) in all): the "
            "demonstration is incomplete"
        )
    return Series(stamp_ns, values, frame_id, count)


def unit_continuous(src: Path, what: str, q: FloatArray, t: FloatArray) -> FloatArray:
    """Quaternions normalised, each sign chosen to follow the previous one; ``what`` names them
    in the error when one is no rotation ("the orientation on '/topic'")."""
    norm = np.linalg.norm(q, axis=1)
    bad = ~(norm >= MIN_QUATERNION_NORM)  # also NaN
    if bad.any():
        i = int(np.argmax(bad))
        raise DemonstrationError(
            f"{src}: {what} at t = {t[i]:.3f} s is not a rotation "
            f"(quaternion norm {norm[i]:.3g}), {int(bad.sum())} message(s) in all"
        )
    return quat_sign_continuous(q)


def interp_rows(x: FloatArray, xp: FloatArray, fp: FloatArray) -> FloatArray:
    """Linear interpolation of each column of ``fp`` (sampled at ``xp``) at ``x``."""
    out: FloatArray = np.column_stack([np.interp(x, xp, fp[:, k]) for k in range(fp.shape[1])])
    return out


def read_bag(
    path: str | Path,
    *,
    pose_topic: str = DEFAULT_POSE_TOPIC,
    wrench_topic: str = DEFAULT_WRENCH_TOPIC,
    rate_hz: float = DEFAULT_RATE_HZ,
) -> Demonstration:
    """The demonstration in a ROS 2 bag (a directory, or its ``.mcap``/``.db3`` file alone),
    resampled at ``rate_hz`` onto the overlap of the two topics (see the module docstring).

    The result is not checked further (:func:`~tactile_dsl.teach.sources.load_demonstration`
    does that)."""
    src = Path(path)
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise DemonstrationError(f"{src}: the resampling rate must be positive, not {rate_hz} Hz")
    raw = read_messages(
        src,
        (
            (pose_topic, POSE_TYPE, "the tool-tip pose"),
            (wrench_topic, WRENCH_TYPE, "the wrench of the tool on the workpiece"),
        ),
    )
    pose = timed_series(src, pose_topic, "the tool-tip pose", raw[pose_topic], _pose_rows)
    wrench = timed_series(src, wrench_topic, "the wrench", raw[wrench_topic], _wrench_rows)
    del raw

    start = max(int(pose.stamp_ns[0]), int(wrench.stamp_ns[0]))
    stop = min(int(pose.stamp_ns[-1]), int(wrench.stamp_ns[-1]))
    if stop <= start:
        origin = min(int(pose.stamp_ns[0]), int(wrench.stamp_ns[0]))

        def span(s: Series) -> str:
            return f"{(s.stamp_ns[0] - origin) / NS:.3f}–{(s.stamp_ns[-1] - origin) / NS:.3f} s"

        raise DemonstrationError(
            f"{src}: the pose ('{pose_topic}', {span(pose)}) and the wrench ('{wrench_topic}', "
            f"{span(wrench)}, from the first message) do not overlap in time"
        )
    n = math.floor((stop - start) / NS * rate_hz + 1e-9) + 1
    t: FloatArray = np.arange(n, dtype=np.float64) / rate_hz
    # times relative to the start of the overlap: differences of int64 ns, exact as floats
    xp_pose: FloatArray = (pose.stamp_ns - start).astype(np.float64) / NS
    xp_wrench: FloatArray = (wrench.stamp_ns - start).astype(np.float64) / NS
    quat = unit_continuous(
        src, f"the orientation on '{pose_topic}'", pose.values[:, 3:7], xp_pose - xp_pose[0]
    )
    return Demonstration(
        source=f"{path} (pose {pose_topic}, wrench {wrench_topic})",
        t=t,
        position=interp_rows(t, xp_pose, pose.values[:, 0:3]),
        quaternion=quat_slerp(t, xp_pose, quat),
        wrench=interp_rows(t, xp_wrench, wrench.values),
        scene=None,
        tool=None,
        meta={
            "frame_id": pose.frame_id,
            "pose_messages": pose.count,
            "wrench_messages": wrench.count,
        },
    )
