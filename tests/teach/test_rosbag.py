"""ROS 2 bags in and out (tactile_dsl.teach.rosbag): round trips through both storages, resampling
of topics recorded at other rates and times, and the errors of bags that cannot be taught from.

The bags of the resampling and error tests are written here with rosbags directly (not with
write_bag), so that what read_bag gets is independent of the code under test."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Literal

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.stores import ros2_humble as humble

from tactile_dsl.errors import TskillError
from tactile_dsl.teach.demonstration import Demonstration, DemonstrationError
from tactile_dsl.teach.rosbag import (
    DEFAULT_POSE_TOPIC,
    DEFAULT_WRENCH_TOPIC,
    read_bag,
)
from tactile_dsl.teach.sources import load_demonstration

from .bags import write_bag

STORE = get_typestore(Stores.ROS2_HUMBLE)
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"
STRING_TYPE = "std_msgs/msg/String"
T0_NS = 1_700_000_000_000_000_000  # write_bag's default start
RATE = 1000.0  # [Hz]
DURATION = 3.0  # [s]
TURN = 2.0  # the rotation about z over the demonstration [rad]


# --- the synthetic demonstration, as functions of time -------------------------------------------


def position_at(t: np.ndarray) -> np.ndarray:
    """A smooth path: a sideways arc, an approach and a descent [m]."""
    return np.column_stack((0.40 + 0.05 * np.sin(1.3 * t), -0.02 + 0.03 * t, 0.30 - 0.01 * t**2))


def quaternion_at(t: np.ndarray) -> np.ndarray:
    """(w, x, y, z), turning about z at a constant rate by TURN over DURATION."""
    angle = TURN * t / DURATION
    zero = np.zeros_like(t)
    return np.column_stack((np.cos(angle / 2), zero, zero, np.sin(angle / 2)))


def _ramp(t: np.ndarray, t_on: float, t_off: float, rise: float) -> np.ndarray:
    """0 → 1 over [t_on, t_on + rise] and back over [t_off - rise, t_off], raised-cosine edges."""
    up = np.clip((t - t_on) / rise, 0.0, 1.0)
    down = np.clip((t_off - t) / rise, 0.0, 1.0)
    return np.minimum(0.5 - 0.5 * np.cos(np.pi * up), 0.5 - 0.5 * np.cos(np.pi * down))


def wrench_at(t: np.ndarray) -> np.ndarray:
    """A 5 N press (−z, the tool on the workpiece) between 1 s and 2 s, with 0.1 s edges, some
    sideways force and a torque about z [N, Nm]."""
    press = _ramp(t, 1.0, 2.0, 0.1)
    zero = np.zeros_like(t)
    return np.column_stack(
        (
            0.5 * np.sin(2 * np.pi * t),
            zero,
            -5.0 * press,
            zero,
            0.01 * press,
            0.02 * np.cos(3.0 * t),
        )
    )


@pytest.fixture
def demo() -> Demonstration:
    t = np.arange(round(DURATION * RATE)) / RATE
    return Demonstration(
        source="synthetic",
        t=t,
        position=position_at(t),
        quaternion=quaternion_at(t),
        wrench=wrench_at(t),
    )


# --- bags written with rosbags directly ----------------------------------------------------------


def _stamp(ns: int) -> humble.std_msgs__msg__Header:
    return humble.std_msgs__msg__Header(
        stamp=humble.builtin_interfaces__msg__Time(sec=ns // 10**9, nanosec=ns % 10**9),
        frame_id="task",
    )


def pose_msg(ns: int, p: Iterable[float], q: Iterable[float]) -> object:
    x, y, z = (float(v) for v in p)
    qw, qx, qy, qz = (float(v) for v in q)
    return humble.geometry_msgs__msg__PoseStamped(
        header=_stamp(ns),
        pose=humble.geometry_msgs__msg__Pose(
            position=humble.geometry_msgs__msg__Point(x=x, y=y, z=z),
            orientation=humble.geometry_msgs__msg__Quaternion(x=qx, y=qy, z=qz, w=qw),
        ),
    )


def wrench_msg(ns: int, w: Iterable[float]) -> object:
    fx, fy, fz, mx, my, mz = (float(v) for v in w)
    vec = humble.geometry_msgs__msg__Vector3
    return humble.geometry_msgs__msg__WrenchStamped(
        header=_stamp(ns),
        wrench=humble.geometry_msgs__msg__Wrench(
            force=vec(x=fx, y=fy, z=fz), torque=vec(x=mx, y=my, z=mz)
        ),
    )


def string_msg(text: str) -> object:
    return humble.std_msgs__msg__String(data=text)


Messages = list[tuple[int, object]]  # (log time [ns], message)


def raw_bag(path: Path, topics: dict[str, tuple[str, Messages]], storage: str = "mcap") -> Path:
    """A bag with the given messages per topic, written in the order given."""
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        for topic, (msgtype, messages) in topics.items():
            conn = writer.add_connection(topic, msgtype, typestore=STORE)
            for log_ns, msg in messages:
                writer.write(conn, log_ns, STORE.serialize_cdr(msg, msgtype))
    return path


def pose_messages(t: np.ndarray) -> Messages:
    """The synthetic pose at times t [s], stamped T0_NS + t."""
    stamps = [T0_NS + round(x * 1e9) for x in t]
    return [
        (ns, pose_msg(ns, p, q))
        for ns, p, q in zip(stamps, position_at(t), quaternion_at(t), strict=True)
    ]


def wrench_messages(t: np.ndarray) -> Messages:
    """The synthetic wrench at times t [s], stamped T0_NS + t."""
    stamps = [T0_NS + round(x * 1e9) for x in t]
    return [(ns, wrench_msg(ns, w)) for ns, w in zip(stamps, wrench_at(t), strict=True)]


def assert_same_rotation(q: np.ndarray, ref: np.ndarray, tol: float) -> None:
    """Each row of q equal to ref's up to sign; q unit norm and sign-continuous."""
    err = np.minimum(np.abs(q - ref).max(axis=1), np.abs(q + ref).max(axis=1))
    assert err.max() <= tol, f"quaternion off by {err.max():.3g}"
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) > 0), "quaternion sign flips"


def interpolation_bound(f: Callable[[np.ndarray], np.ndarray], h: float, span: float) -> float:
    """The error bound of linear interpolation between samples h apart, h²/8 · max|f''|, with
    f'' estimated by second differences on a fine grid (and a margin of 10 %)."""
    fine = 1e-5
    x = np.arange(0.0, span, fine)
    second = np.abs(np.diff(f(x), n=2, axis=0)).max() / fine**2
    return 1.1 * h**2 / 8 * float(second) + 1e-12


# --- round trips ---------------------------------------------------------------------------------


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_round_trip_with_other_topic_names(
    tmp_path: Path, demo: Demonstration, storage: Literal["mcap", "sqlite3"]
) -> None:
    pose_topic, wrench_topic = "/robot/tcp_pose", "/ft/wrench_on_workpiece"
    bag = write_bag(
        tmp_path / "bag",
        demo,
        pose_topic=pose_topic,
        wrench_topic=wrench_topic,
        storage=storage,
        frame_id="board",
    )
    assert bag == tmp_path / "bag"
    suffix = ".mcap" if storage == "mcap" else ".db3"
    assert [p.suffix for p in bag.iterdir() if p.name != "metadata.yaml"] == [suffix]

    back = read_bag(bag, pose_topic=pose_topic, wrench_topic=wrench_topic)
    assert back.source == f"{bag} (pose /robot/tcp_pose, wrench /ft/wrench_on_workpiece)"
    assert back.meta == {"frame_id": "board", "pose_messages": 3000, "wrench_messages": 3000}
    assert back.scene is None and back.tool is None
    np.testing.assert_allclose(back.t, demo.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.position, demo.position, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.wrench, demo.wrench, rtol=0, atol=1e-9)
    assert_same_rotation(back.quaternion, demo.quaternion, 1e-9)
    assert back.wrench[:, 2].min() == pytest.approx(-5.0, abs=1e-9)

    # the storage file alone reads the same; the defaults find nothing
    alone = read_bag(bag / f"bag{suffix}", pose_topic=pose_topic, wrench_topic=wrench_topic)
    np.testing.assert_array_equal(alone.wrench, back.wrench)
    with pytest.raises(DemonstrationError, match="no topic '/tskill/tool_pose'"):
        read_bag(bag)


def test_load_demonstration_reads_and_checks_a_bag(tmp_path: Path, demo: Demonstration) -> None:
    bag = write_bag(tmp_path / "bag", demo, storage="sqlite3")
    loaded = load_demonstration(bag / "bag.db3")
    assert loaded.dt == pytest.approx(1e-3, abs=1e-12)
    assert loaded.duration == pytest.approx(2.999, abs=1e-9)
    expected = np.linalg.norm(wrench_at(loaded.t)[:, :3], axis=1)
    np.testing.assert_allclose(loaded.force, expected, atol=1e-9)
    assert 5.0 < loaded.force.max() < 5.03  # the press, and some sideways force


def test_stride_writes_every_nth_sample(tmp_path: Path, demo: Demonstration) -> None:
    bag = write_bag(tmp_path / "bag", demo, stride=10, start_time_ns=5 * 10**9)
    back = read_bag(bag, rate_hz=100.0)
    assert back.meta["pose_messages"] == 300
    np.testing.assert_allclose(back.t, demo.t[::10], atol=1e-12)
    np.testing.assert_allclose(back.position, demo.position[::10], atol=1e-9)
    np.testing.assert_allclose(back.wrench, demo.wrench[::10], atol=1e-9)


# --- resampling ----------------------------------------------------------------------------------


def test_wrench_at_another_rate_and_time_is_resampled_onto_the_pose(tmp_path: Path) -> None:
    """Pose at 1 kHz from T0; wrench every 2 ms from T0 + 0.2503 s to past the pose's end. The
    result spans the overlap, t = 0 at the wrench's first stamp; the wrench matches the original
    within the bound of linear interpolation between samples 2 ms apart."""
    offset = 0.2503  # [s], not on either grid
    t_pose = np.arange(3000) / 1000.0
    t_wrench = offset + np.arange(1600) * 0.002  # to 3.4483 s
    bag = raw_bag(
        tmp_path / "bag",
        {
            DEFAULT_POSE_TOPIC: (POSE_TYPE, pose_messages(t_pose)),
            DEFAULT_WRENCH_TOPIC: (WRENCH_TYPE, wrench_messages(t_wrench)),
        },
    )
    back = read_bag(bag)
    overlap = 2.999 - offset
    assert len(back.t) == math.floor(overlap * 1000 + 1e-9) + 1 == 2749
    np.testing.assert_allclose(back.t, np.arange(2749) / 1000.0, atol=1e-12)
    assert back.meta["pose_messages"] == 3000 and back.meta["wrench_messages"] == 1600

    t_abs = back.t + offset  # in the pose's time
    wrench_tol = interpolation_bound(wrench_at, 0.002, 3.2)
    assert 1e-4 < wrench_tol < 2e-3  # the press's edges dominate: ~1 mN
    wrench_err = np.abs(back.wrench - wrench_at(t_abs)).max()
    assert wrench_err <= wrench_tol, f"wrench off by {wrench_err:.3g} N (bound {wrench_tol:.3g})"
    assert back.wrench[:, 2].min() == pytest.approx(-5.0, abs=wrench_tol)

    pos_tol = interpolation_bound(position_at, 0.001, 3.0)
    assert np.abs(back.position - position_at(t_abs)).max() <= pos_tol
    # a constant-rate turn: slerp between neighbours is exact
    assert_same_rotation(back.quaternion, quaternion_at(t_abs), 1e-9)


def test_unsorted_duplicate_and_sign_flipped_samples(tmp_path: Path) -> None:
    t = np.arange(1000) / 1000.0
    poses = pose_messages(t)
    # q and −q alternate (one rotation): the output must still be sign-continuous
    for i in range(1, len(poses), 2):
        ns, _ = poses[i]
        q = quaternion_at(t[i : i + 1])[0]
        poses[i] = (ns, pose_msg(ns, position_at(t[i : i + 1])[0], -q))
    rng = np.random.default_rng(7)
    shuffled = [poses[i][1] for i in rng.permutation(len(poses))] + [m for _, m in poses[10:20]]
    wrenches = [m for _, m in wrench_messages(t)]
    wrenches = wrenches[::-1] + wrenches[:5]  # + duplicates

    def logged(messages: list[object]) -> Messages:  # received in this order, 1 µs apart
        return [(T0_NS + 1000 * k, m) for k, m in enumerate(messages)]

    bag = raw_bag(
        tmp_path / "bag",
        {
            DEFAULT_POSE_TOPIC: (POSE_TYPE, logged(shuffled)),
            DEFAULT_WRENCH_TOPIC: (WRENCH_TYPE, logged(wrenches)),
        },
        storage="sqlite3",
    )
    back = read_bag(bag)
    assert back.meta["pose_messages"] == 1010 and back.meta["wrench_messages"] == 1005
    np.testing.assert_allclose(back.t, t, atol=1e-12)
    np.testing.assert_allclose(back.position, position_at(t), atol=1e-12)
    np.testing.assert_allclose(back.wrench, wrench_at(t), atol=1e-12)
    assert_same_rotation(back.quaternion, quaternion_at(t), 1e-12)


def test_zero_stamps_fall_back_to_the_log_time(tmp_path: Path) -> None:
    t = np.arange(1000) / 1000.0
    log_ns = [T0_NS + round(x * 1e9) for x in t]
    unstamped = [(ns, wrench_msg(0, w)) for ns, w in zip(log_ns, wrench_at(t), strict=True)]
    bag = raw_bag(
        tmp_path / "bag",
        {
            DEFAULT_POSE_TOPIC: (POSE_TYPE, pose_messages(t)),
            DEFAULT_WRENCH_TOPIC: (WRENCH_TYPE, unstamped),
        },
    )
    back = read_bag(bag)
    assert len(back.t) == 1000
    np.testing.assert_allclose(back.wrench, wrench_at(t), atol=1e-6)


# --- bags that cannot be taught from -------------------------------------------------------------


def test_missing_topic_lists_the_topics_present(tmp_path: Path) -> None:
    t = np.arange(10) / 1000.0
    bag = raw_bag(
        tmp_path / "bag",
        {
            DEFAULT_POSE_TOPIC: (POSE_TYPE, pose_messages(t)),
            "/x": (STRING_TYPE, [(T0_NS, string_msg("hello"))]),
        },
    )
    with pytest.raises(DemonstrationError) as err:
        read_bag(bag)
    assert str(err.value) == (
        f"{bag}: no topic '/tskill/tool_wrench' in the bag; it has "
        "/tskill/tool_pose (geometry_msgs/msg/PoseStamped), /x (std_msgs/msg/String)"
    )
    with pytest.raises(DemonstrationError, match="no topic '/a' nor '/b' in the bag; it has /t"):
        read_bag(bag, pose_topic="/a", wrench_topic="/b")


def test_wrong_message_type_on_the_wrench_topic(tmp_path: Path) -> None:
    t = np.arange(10) / 1000.0
    bag = raw_bag(
        tmp_path / "bag",
        {
            DEFAULT_POSE_TOPIC: (POSE_TYPE, pose_messages(t)),
            DEFAULT_WRENCH_TOPIC: (STRING_TYPE, [(T0_NS + i, string_msg("5 N")) for i in range(3)]),
        },
    )
    with pytest.raises(DemonstrationError) as err:
        read_bag(bag)
    message = str(err.value)
    assert message.startswith(f"{bag}: the topic '/tskill/tool_wrench' carries std_msgs/msg/String")
    assert "expected geometry_msgs/msg/WrenchStamped" in message
    # and the other way round: a pose topic given as the wrench
    with pytest.raises(DemonstrationError, match="carries geometry_msgs/msg/PoseStamped, expected"):
        read_bag(bag, wrench_topic=DEFAULT_POSE_TOPIC)


def test_too_few_messages_and_no_overlap(tmp_path: Path) -> None:
    t = np.arange(1000) / 1000.0
    one = raw_bag(
        tmp_path / "one",
        {
            DEFAULT_POSE_TOPIC: (POSE_TYPE, pose_messages(t)),
            DEFAULT_WRENCH_TOPIC: (WRENCH_TYPE, wrench_messages(t[:1])),
        },
    )
    with pytest.raises(DemonstrationError, match=r"'/tskill/tool_wrench' .* has 1 message\(s\)"):
        read_bag(one)
    same = raw_bag(
        tmp_path / "same",
        {
            DEFAULT_POSE_TOPIC: (POSE_TYPE, pose_messages(t)),
            DEFAULT_WRENCH_TOPIC: (WRENCH_TYPE, wrench_messages(t[:1]) * 4),
        },
    )
    with pytest.raises(DemonstrationError, match="all have the same time stamp"):
        read_bag(same)
    apart = raw_bag(
        tmp_path / "apart",
        {
            DEFAULT_POSE_TOPIC: (POSE_TYPE, pose_messages(t)),
            DEFAULT_WRENCH_TOPIC: (WRENCH_TYPE, wrench_messages(t + 2.0)),
        },
    )
    with pytest.raises(DemonstrationError) as err:
        read_bag(apart)
    assert "0.000–0.999 s" in str(err.value) and "2.000–2.999 s" in str(err.value)
    assert "do not overlap in time" in str(err.value)
    with pytest.raises(DemonstrationError, match="rate must be positive"):
        read_bag(apart, rate_hz=0.0)


def _bag_of(
    tmp_path: Path, demo: Demonstration, storage: Literal["mcap", "sqlite3"] = "mcap"
) -> Path:
    return write_bag(tmp_path / f"good_{storage}", demo, storage=storage)


def test_a_zero_quaternion_is_not_a_rotation(tmp_path: Path) -> None:
    t = np.arange(1000) / 1000.0
    poses = pose_messages(t)
    ns = poses[500][0]
    poses[500] = (ns, pose_msg(ns, (0.4, 0.0, 0.3), (0.0, 0.0, 0.0, 0.0)))
    bag = raw_bag(
        tmp_path / "bag",
        {
            DEFAULT_POSE_TOPIC: (POSE_TYPE, poses),
            DEFAULT_WRENCH_TOPIC: (WRENCH_TYPE, wrench_messages(t)),
        },
    )
    with pytest.raises(DemonstrationError, match=r"at t = 0\.500 s is not a rotation"):
        read_bag(bag)


def _missing(good: Path, tmp: Path) -> Path:
    return tmp / "nothing-here"


def _plain_directory(good: Path, tmp: Path) -> Path:
    (tmp / "plain").mkdir()
    (tmp / "plain" / "a.txt").write_text("a")
    return tmp / "plain"


def _text_file(good: Path, tmp: Path) -> Path:
    (tmp / "notes.txt").write_text("hi")
    return tmp / "notes.txt"


def _random_mcap(good: Path, tmp: Path) -> Path:
    (good / "good_mcap.mcap").write_bytes(np.random.default_rng(3).bytes(4096))
    return good


def _truncated_mcap(good: Path, tmp: Path) -> Path:
    (tmp / "cut.mcap").write_bytes((good / "good_mcap.mcap").read_bytes()[:5000])
    return tmp / "cut.mcap"


def _garbage_db3(good: Path, tmp: Path) -> Path:
    (tmp / "junk.db3").write_bytes(b"SQLite format 2\0" + bytes(2000))
    return tmp / "junk.db3"


def _garbage_metadata(good: Path, tmp: Path) -> Path:
    (good / "metadata.yaml").write_text("rosbag2: [unclosed")
    return good


def _storage_file_deleted(good: Path, tmp: Path) -> Path:
    (good / "good_mcap.mcap").unlink()
    return good


UNREADABLE = "cannot read the bag (corrupt or unreadable)"
CORRUPTIONS: dict[str, tuple[Callable[[Path, Path], Path], str]] = {
    # name: (make the path from a good MCAP bag and tmp_path, what the message must say)
    "missing": (_missing, "no such file or directory"),
    "plain directory": (_plain_directory, "not a ROS 2 bag directory (it has no metadata.yaml)"),
    "text file": (_text_file, "not a ROS 2 bag (expected a bag directory"),
    "random mcap": (_random_mcap, UNREADABLE),
    "truncated mcap": (_truncated_mcap, UNREADABLE),
    "garbage db3": (_garbage_db3, UNREADABLE),
    "garbage metadata": (_garbage_metadata, UNREADABLE),
    "storage file deleted": (
        _storage_file_deleted,
        f"{UNREADABLE}: Some database files are missing",
    ),
}


@pytest.mark.parametrize("case", sorted(CORRUPTIONS))
def test_not_a_bag_or_corrupt(tmp_path: Path, demo: Demonstration, case: str) -> None:
    make, says = CORRUPTIONS[case]
    good = _bag_of(tmp_path, demo)
    path = make(good, tmp_path)
    with pytest.raises(DemonstrationError) as err:
        read_bag(path)
    assert str(err.value).startswith(f"{path}: ")
    assert says in str(err.value)
    assert "Traceback" not in str(err.value)


def test_a_corrupt_storage_file_is_reported_through_load_demonstration(
    tmp_path: Path, demo: Demonstration
) -> None:
    good = _bag_of(tmp_path, demo, "sqlite3")
    db = good / "good_sqlite3.db3"
    db.write_bytes(db.read_bytes()[:1024])
    with pytest.raises(DemonstrationError, match="cannot read the bag"):
        load_demonstration(good)


# --- writing -------------------------------------------------------------------------------------


def test_write_bag_refuses_to_overwrite(tmp_path: Path, demo: Demonstration) -> None:
    bag = write_bag(tmp_path / "bag", demo)
    before = {p.name: p.stat().st_mtime_ns for p in bag.iterdir()}
    with pytest.raises(TskillError, match="already exists"):
        write_bag(bag, demo, storage="sqlite3")
    assert {p.name: p.stat().st_mtime_ns for p in bag.iterdir()} == before
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(TskillError, match="already exists"):
        write_bag(empty, demo)
    assert list(empty.iterdir()) == []
    file = tmp_path / "file.mcap"
    file.write_text("mine")
    with pytest.raises(TskillError, match="already exists"):
        write_bag(file, demo)
    assert file.read_text() == "mine"
    # the bag written first is intact
    np.testing.assert_allclose(read_bag(bag).wrench, demo.wrench, atol=1e-9)


def test_write_bag_rejects_bad_arguments(tmp_path: Path, demo: Demonstration) -> None:
    with pytest.raises(TskillError, match="unknown bag storage 'rosbag1'"):
        write_bag(tmp_path / "a", demo, storage="rosbag1")  # type: ignore[arg-type]
    with pytest.raises(TskillError, match="stride must be at least 1"):
        write_bag(tmp_path / "b", demo, stride=0)
    with pytest.raises(TskillError, match="two topics"):
        write_bag(tmp_path / "c", demo, wrench_topic=DEFAULT_POSE_TOPIC)
    with pytest.raises(TskillError, match="outside what a ROS 2 time holds"):
        write_bag(tmp_path / "d", demo, start_time_ns=-(10**9))
    assert list(tmp_path.iterdir()) == []
