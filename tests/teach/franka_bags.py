"""Writing a demonstration as franka_ros2 would record it, for the tests of reading one: a ROS 2
bag of ``franka_msgs/msg/FrankaRobotState`` written with rosbags, the robot's frames computed
from the demonstration's with pinocchio's SE3 and Force (independently of the reader's own
quaternion arithmetic).

The inverse of :func:`tactile_dsl.teach.franka_bag.read_franka_bag`: the tool tip in the task
frame becomes O_T_EE through the task frame's pose O_T_T, the tool's F_T_tip and the robot's
F_T_EE; the wrench the tool exerts about its tip becomes O_F_ext_hat_K about the stiffness
frame's origin (EE_T_K), times the sign the robot reports it with."""

from __future__ import annotations

import dataclasses
import sqlite3
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pinocchio as pin
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys.store import Typestore

from tactile_dsl.teach.demonstration import Demonstration
from tactile_dsl.teach.franka_bag import DEFAULT_STATE_TOPIC, STATE_TYPE, franka_typestore
from tactile_dsl.teach.rosbag import NS

__all__ = ["FRANKA_HAND_F_T_EE", "se3", "write_franka_bag", "zero_message"]

Pose7 = tuple[float, float, float, float, float, float, float]  # x, y, z, qw, qx, qy, qz

# the Franka Hand's default end effector: 0.1034 m along the flange's z, turned -45° about it
FRANKA_HAND_F_T_EE: Pose7 = (0.0, 0.0, 0.1034, 0.9238795325, 0.0, 0.0, -0.3826834324)


def se3(pose: Pose7 | np.ndarray) -> pin.SE3:
    """x, y, z, qw, qx, qy, qz -> SE3."""
    x, y, z, qw, qx, qy, qz = (float(v) for v in pose)
    q = pin.Quaternion(qw, qx, qy, qz)
    q.normalize()
    return pin.SE3(q.matrix(), np.array([x, y, z]))


def zero_message(store: Typestore, msgtype: str) -> Any:
    """A message of ``msgtype`` with every field zero, empty or false."""
    _, fields = store.fielddefs[msgtype]
    values: dict[str, Any] = {}
    for name, (node, spec) in fields:
        values[name] = _zero(store, int(node), spec)
    return store.types[msgtype](**values)


def _zero(store: Typestore, node: int, spec: Any) -> Any:
    if node == 1:  # a base type
        base = spec[0]
        if base == "string":
            return ""
        if base == "bool":
            return False
        return 0.0 if base.startswith("float") else 0
    if node == 2:  # a message
        return zero_message(store, spec)
    (elem_node, elem_spec), length = spec
    if int(elem_node) == 1 and elem_spec[0] not in ("string", "bool"):
        return np.zeros(length if node == 3 else 0, dtype=np.dtype(elem_spec[0]))
    return [_zero(store, int(elem_node), elem_spec) for _ in range(length if node == 3 else 0)]


def _pose_msg(template: Any, placement: pin.SE3, stamp: Any) -> Any:
    q = pin.Quaternion(placement.rotation)
    p = placement.translation
    pose = dataclasses.replace(
        template.pose,
        position=dataclasses.replace(template.pose.position, x=p[0], y=p[1], z=p[2]),
        orientation=dataclasses.replace(template.pose.orientation, x=q.x, y=q.y, z=q.z, w=q.w),
    )
    return dataclasses.replace(
        template, header=dataclasses.replace(template.header, stamp=stamp), pose=pose
    )


def write_franka_bag(
    path: Path,
    demo: Demonstration,
    *,
    task_pose: Pose7,
    tip: Pose7,
    f_t_ee: Pose7 = FRANKA_HAND_F_T_EE,
    ee_t_k: Pose7 = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
    wrench_sign: float = 1.0,
    topic: str = DEFAULT_STATE_TOPIC,
    storage: Literal["mcap", "sqlite3"] = "mcap",
    definitions: bool = True,
    robot_mode: np.ndarray | None = None,
    start_time_ns: int = 1_700_000_000_000_000_000,
) -> Path:
    """Write ``demo`` as a bag of franka_ros2's robot state on ``topic``, one message per sample,
    stamped ``start_time_ns + t``: ``tip`` is the tool's F_T_tip, ``f_t_ee`` and ``ee_t_k`` the
    robot's end-effector and stiffness frames, ``wrench_sign`` −1 for a robot that reports the
    wrench applied to it; ``definitions`` False leaves no message definitions in a sqlite3
    bag (as Humble's); ``robot_mode`` (n,) the mode of each sample (default: move, 2)."""
    store = franka_typestore()
    o_t_t, f_t_tip, f_t_ee_, ee_t_k_ = se3(task_pose), se3(tip), se3(f_t_ee), se3(ee_t_k)
    tip_t_ee = f_t_tip.inverse() * f_t_ee_
    template = zero_message(store, STATE_TYPE)
    time_cls = type(template.header.stamp)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    modes = robot_mode if robot_mode is not None else np.full(len(demo.t), 2)
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conn = writer.add_connection(topic, STATE_TYPE, typestore=store)
        for i, t in enumerate(demo.t):
            ns = start_time_ns + round(float(t) * NS)
            stamp = time_cls(sec=ns // NS, nanosec=ns % NS)
            w, x, y, z = demo.quaternion[i]
            t_t_tip = pin.SE3(
                pin.Quaternion(w, x, y, z).normalized().matrix(), demo.position[i].copy()
            )
            o_t_tip = o_t_t * t_t_tip
            o_t_ee = o_t_tip * tip_t_ee
            o_t_k = o_t_ee * ee_t_k_
            # the wrench at the tip, in T -> in O about the tip -> about K's origin, in O
            f_t = pin.Force(demo.wrench[i, :3].copy(), demo.wrench[i, 3:].copy())
            f_o_tip = pin.SE3(o_t_t.rotation, np.zeros(3)).act(f_t)
            shift = pin.SE3(np.eye(3), o_t_tip.translation - o_t_k.translation)
            f_o_k = shift.act(f_o_tip)  # the same wrench, its torque about K's origin
            wrench = wrench_sign * f_o_k.vector
            msg_wrench = template.o_f_ext_hat_k
            msg = dataclasses.replace(
                template,
                header=dataclasses.replace(template.header, stamp=stamp, frame_id="panda_link0"),
                o_t_ee=_pose_msg(template.o_t_ee, o_t_ee, stamp),
                f_t_ee=_pose_msg(template.f_t_ee, f_t_ee_, stamp),
                ee_t_k=_pose_msg(template.ee_t_k, ee_t_k_, stamp),
                o_f_ext_hat_k=dataclasses.replace(
                    msg_wrench,
                    header=dataclasses.replace(msg_wrench.header, stamp=stamp),
                    wrench=dataclasses.replace(
                        msg_wrench.wrench,
                        force=dataclasses.replace(
                            msg_wrench.wrench.force, x=wrench[0], y=wrench[1], z=wrench[2]
                        ),
                        torque=dataclasses.replace(
                            msg_wrench.wrench.torque, x=wrench[3], y=wrench[4], z=wrench[5]
                        ),
                    ),
                ),
                robot_mode=int(modes[i]),
                time=float(t),
            )
            writer.write(conn, ns, store.serialize_cdr(msg, STATE_TYPE))
    if not definitions:
        if storage != "sqlite3":
            raise ValueError("an MCAP bag always carries its schemas")
        # a bag as Humble's sqlite3 storage writes it: no message definitions
        for db in path.glob("*.db3"):
            with sqlite3.connect(db) as con:
                con.execute("DELETE FROM message_definitions")
            con.close()
    return path
