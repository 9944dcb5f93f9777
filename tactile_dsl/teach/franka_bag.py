"""Demonstrations in a ROS 2 bag of a Panda taught through ``franka_ros2``
(:func:`read_franka_bag`), read with ``rosbags``, without ROS.

What franka_ros2 publishes. Its ``franka_robot_state_broadcaster`` controller publishes the
robot's whole state, once per controller update it gets the lock for, as
``franka_msgs/msg/FrankaRobotState`` on ``~/robot_state`` (by default
:data:`DEFAULT_STATE_TOPIC`), its ``header.stamp`` the controller's time of the update. The
message's definition, with the three custom types it nests, is :data:`MESSAGE_DEFINITIONS`, as
``franka_msgs/msg/*.msg`` at frankaemika/franka_ros2 commit 40cf08b (branch ``humble``,
franka_msgs 0.1.13, January 2024), the newest that could be looked up. A bag that carries the
definitions of its messages (MCAP, and sqlite3 from rosbag2 Iron on) is decoded by its own; one
that does not (sqlite3 of Humble) by these, registered with rosbags as custom types.

What is taken from each message (poses are ``geometry_msgs/PoseStamped``, the quaternion
(x, y, z, w) on the wire, (w, x, y, z) here):

- ``o_t_ee``: O_T_EE, the measured end effector in the robot's base frame O;
- ``f_t_ee``: F_T_EE, the end effector in the flange frame F (the robot's end-effector setting);
- ``ee_t_k``: EE_T_K, the stiffness frame K in the end effector (only its origin is used);
- ``o_f_ext_hat_k``: O_F_ext_hat_K, the estimated external wrench on K, expressed in O, its
  torque about K's origin [N, Nm];
- ``robot_mode``: a warning names the time of any sample in reflex, user-stopped or automatic
  error recovery mode (the robot stopped the demonstration there).

The conversion into a demonstration (the tool tip in the task frame T, the wrench the tool exerts
on the workpiece about the tip, in T):

- the tip: O_T_tip = O_T_EE · (F_T_EE)⁻¹ · F_T_tip, F_T_tip the skill's tool (its ``tip`` and
  ``tip_orientation``); without a tool the end effector is taken as the tip;
- the wrench: s · O_F_ext_hat_K, its torque moved to the tip, m_tip = m_K + (p_K − p_tip) × f;
  the sign s is +1 when the robot reports the wrench it exerts (the default, what robot users
  report; see :mod:`tactile_dsl.backends.franka_backend`, whose ``--franka-wrench`` option this
  shares), −1 when it reports the wrench applied to it;
- the task frame: p = R_Tᵀ (p_tip − p_T), q = q̄_T ∗ q_tip, f and m rotated by R_Tᵀ; O_T_T is
  given (``tskill teach --task-pose``), as ``tskill run --backend franka`` is given it.

Time and resampling are the PoseStamped/WrenchStamped reader's (:mod:`.rosbag`): header stamps
(log times when all are zero), sorted, a repeated stamp kept once, a gap refused, and a uniform
time base of ``rate_hz`` with the position and wrench interpolated linearly and the orientation
by slerp. Everything that makes a bag unusable is a
:class:`~tactile_dsl.teach.demonstration.DemonstrationError` that names the bag.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import get_types_from_msg
from rosbags.typesys.store import Typestore

from ..compiled import FloatArray
from ..geometry import quat_conj, quat_mul, quat_sign_continuous, quat_slerp
from .demonstration import Demonstration, DemonstrationError
from .rosbag import (
    DEFAULT_RATE_HZ,
    NS,
    interp_rows,
    read_messages,
    timed_series,
    typestore,
    unit_continuous,
)

__all__ = [
    "DEFAULT_STATE_TOPIC",
    "FRANKA_ROS2_COMMIT",
    "MESSAGE_DEFINITIONS",
    "STATE_TYPE",
    "FrankaFrames",
    "franka_typestore",
    "read_franka_bag",
    "state_topics",
]

FRANKA_ROS2_COMMIT = "40cf08b"  # frankaemika/franka_ros2, branch humble: the definitions below
STATE_TYPE = "franka_msgs/msg/FrankaRobotState"
DEFAULT_STATE_TOPIC = "/franka_robot_state_broadcaster/robot_state"
STOPPED_MODES = {4: "reflex", 5: "user stopped", 6: "automatic error recovery"}  # robot_mode

# The field lists of franka_msgs/msg/*.msg at FRANKA_ROS2_COMMIT (their comments left out). The
# order of the fields is the wire format: CDR decodes them in this order.
MESSAGE_DEFINITIONS: dict[str, str] = {
    "franka_msgs/msg/CollisionIndicators": """
geometry_msgs/Vector3 is_cartesian_linear_collision
geometry_msgs/Vector3 is_cartesian_angular_collision
geometry_msgs/Vector3 is_cartesian_linear_contact
geometry_msgs/Vector3 is_cartesian_angular_contact
float64[7] is_joint_collision
float64[7] is_joint_contact
""",
    "franka_msgs/msg/Elbow": """
float64[2] position
float64[2] desired_position
float64[2] commanded_position
float64[2] commanded_velocity
float64[2] commanded_acceleration
""",
    "franka_msgs/msg/Errors": "".join(
        f"bool {name}\n"
        for name in (
            "joint_position_limits_violation",
            "cartesian_position_limits_violation",
            "self_collision_avoidance_violation",
            "joint_velocity_violation",
            "cartesian_velocity_violation",
            "force_control_safety_violation",
            "joint_reflex",
            "cartesian_reflex",
            "max_goal_pose_deviation_violation",
            "max_path_pose_deviation_violation",
            "cartesian_velocity_profile_safety_violation",
            "joint_position_motion_generator_start_pose_invalid",
            "joint_motion_generator_position_limits_violation",
            "joint_motion_generator_velocity_limits_violation",
            "joint_motion_generator_velocity_discontinuity",
            "joint_motion_generator_acceleration_discontinuity",
            "cartesian_position_motion_generator_start_pose_invalid",
            "cartesian_motion_generator_elbow_limit_violation",
            "cartesian_motion_generator_velocity_limits_violation",
            "cartesian_motion_generator_velocity_discontinuity",
            "cartesian_motion_generator_acceleration_discontinuity",
            "cartesian_motion_generator_elbow_sign_inconsistent",
            "cartesian_motion_generator_start_elbow_invalid",
            "cartesian_motion_generator_joint_position_limits_violation",
            "cartesian_motion_generator_joint_velocity_limits_violation",
            "cartesian_motion_generator_joint_velocity_discontinuity",
            "cartesian_motion_generator_joint_acceleration_discontinuity",
            "cartesian_position_motion_generator_invalid_frame",
            "force_controller_desired_force_tolerance_violation",
            "controller_torque_discontinuity",
            "start_elbow_sign_inconsistent",
            "communication_constraints_violation",
            "power_limit_violation",
            "joint_p2p_insufficient_torque_for_planning",
            "tau_j_range_violation",
            "instability_detected",
        )
    ),
    STATE_TYPE: """
std_msgs/Header header
CollisionIndicators collision_indicators
sensor_msgs/JointState measured_joint_state
sensor_msgs/JointState desired_joint_state
sensor_msgs/JointState measured_joint_motor_state
float64[7] ddq_d
float64[7] dtau_j
sensor_msgs/JointState tau_ext_hat_filtered
Elbow elbow
geometry_msgs/WrenchStamped k_f_ext_hat_k
geometry_msgs/WrenchStamped o_f_ext_hat_k
geometry_msgs/InertiaStamped inertia_ee
geometry_msgs/InertiaStamped inertia_load
geometry_msgs/InertiaStamped inertia_total
geometry_msgs/PoseStamped o_t_ee
geometry_msgs/PoseStamped o_t_ee_d
geometry_msgs/PoseStamped o_t_ee_c
geometry_msgs/PoseStamped f_t_ee
geometry_msgs/PoseStamped ee_t_k
geometry_msgs/TwistStamped o_dp_ee_d
geometry_msgs/TwistStamped o_dp_ee_c
geometry_msgs/AccelStamped o_ddp_ee_c
float64 time
float64 control_command_success_rate
uint8 ROBOT_MODE_OTHER=0
uint8 ROBOT_MODE_IDLE=1
uint8 ROBOT_MODE_MOVE=2
uint8 ROBOT_MODE_GUIDING=3
uint8 ROBOT_MODE_REFLEX=4
uint8 ROBOT_MODE_USER_STOPPED=5
uint8 ROBOT_MODE_AUTOMATIC_ERROR_RECOVERY=6
uint8 robot_mode
Errors current_errors
Errors last_motion_errors
""",
}

# the columns of a message's row (see _state_rows)
_P_EE, _Q_EE = slice(0, 3), slice(3, 7)
_P_FEE, _Q_FEE = slice(7, 10), slice(10, 14)
_P_EEK, _FORCE, _TORQUE, _MODE = slice(14, 17), slice(17, 20), slice(20, 23), 23


def franka_typestore() -> Typestore:
    """ROS 2 Humble's message definitions with franka_msgs' (:data:`MESSAGE_DEFINITIONS`)."""
    store = typestore()
    types: dict[str, Any] = {}
    for name, text in MESSAGE_DEFINITIONS.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


@dataclass(frozen=True)
class FrankaFrames:
    """What turns the robot's frames into a demonstration's: the task frame in the base frame
    (O_T_T: x, y, z [m], qw, qx, qy, qz), the tool tip in the flange frame (F_T_tip; None: the
    robot's end effector is the tip) and the sign of O_F_ext_hat_K (+1: the wrench the robot
    exerts, −1: the wrench applied to it)."""

    task_pose: tuple[float, ...]
    tip_position: tuple[float, float, float] | None = None  # [m]
    tip_orientation: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    wrench_sign: float = 1.0


def state_topics(topics: dict[str, set[str]]) -> list[str]:
    """The topics of a bag (name -> message types) that carry franka_ros2's robot state."""
    return sorted(name for name, types in topics.items() if STATE_TYPE in types)


def _state_rows(items: list[tuple[int, object]]) -> tuple[list[int], list[tuple[float, ...]]]:
    """(header stamps [ns], one row per message: p_ee, q_ee, p_f_ee, q_f_ee, p_ee_k, force,
    torque, robot_mode)."""
    stamps: list[int] = []
    rows: list[tuple[float, ...]] = []
    for _, m in items:
        msg: Any = m
        stamp = msg.header.stamp
        stamps.append(int(stamp.sec) * NS + int(stamp.nanosec))
        row: list[float] = []
        for pose in (msg.o_t_ee.pose, msg.f_t_ee.pose):
            p, q = pose.position, pose.orientation
            row += (p.x, p.y, p.z, q.w, q.x, q.y, q.z)
        k = msg.ee_t_k.pose.position
        f, tq = msg.o_f_ext_hat_k.wrench.force, msg.o_f_ext_hat_k.wrench.torque
        row += (k.x, k.y, k.z, f.x, f.y, f.z, tq.x, tq.y, tq.z, float(msg.robot_mode))
        rows.append(tuple(row))
    return stamps, rows


def _rotate(q: FloatArray, v: FloatArray) -> FloatArray:
    """Vectors v (n, 3) rotated by unit quaternions q (n, 4) or (4,)."""
    w = np.asarray(q)[..., :1]
    u = np.asarray(q)[..., 1:]
    c = np.cross(u, v)
    out: FloatArray = v + 2.0 * (w * c + np.cross(u, c))
    return out


def _stopped_spans(mode: FloatArray, t: FloatArray) -> list[str]:
    """'reflex at 3.200–3.450 s', ... for each run of samples in a stopped mode."""
    spans: list[str] = []
    i = 0
    while i < len(mode):
        m = int(mode[i])
        if m not in STOPPED_MODES:
            i += 1
            continue
        j = i
        while j + 1 < len(mode) and int(mode[j + 1]) == m:
            j += 1
        spans.append(f"{STOPPED_MODES[m]} at {t[i]:.3f}–{t[j]:.3f} s")
        i = j + 1
    return spans


def read_franka_bag(
    path: str | Path,
    frames: FrankaFrames,
    *,
    state_topic: str = DEFAULT_STATE_TOPIC,
    rate_hz: float = DEFAULT_RATE_HZ,
    warn: Callable[[str], None] | None = None,
) -> Demonstration:
    """The demonstration in a bag of franka_ros2's robot state on ``state_topic``: the tool tip
    and its wrench in the task frame (see the module docstring), resampled at ``rate_hz``.
    ``warn`` is told of samples in a stopped robot mode, in one line."""
    src = Path(path)
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise DemonstrationError(f"{src}: the resampling rate must be positive, not {rate_hz} Hz")
    what = "franka_ros2's robot state"
    raw = read_messages(src, ((state_topic, STATE_TYPE, what),), franka_typestore())
    series = timed_series(src, state_topic, what, raw[state_topic], _state_rows)
    del raw
    v = series.values
    t_msg: FloatArray = (series.stamp_ns - series.stamp_ns[0]).astype(np.float64) / NS
    if not np.isfinite(v[:, :_MODE]).all():
        i = int(np.argmax(~np.isfinite(v[:, :_MODE]).all(axis=1)))
        raise DemonstrationError(
            f"{src}: a value on '{state_topic}' at t = {t_msg[i]:.3f} s is not finite"
        )
    q_ee = unit_continuous(src, f"o_t_ee on '{state_topic}'", v[:, _Q_EE], t_msg)
    q_fee = unit_continuous(src, f"f_t_ee on '{state_topic}'", v[:, _Q_FEE], t_msg)
    # the tip in O: O_T_EE · (F_T_EE)⁻¹ · F_T_tip
    if frames.tip_position is not None:
        tip_f = np.asarray(frames.tip_position, float)
        q_tip_f = np.asarray(frames.tip_orientation, float)
        ee_tip = _rotate(quat_conj(q_fee), tip_f[None, :] - v[:, _P_FEE])
        q_ee_tip = quat_mul(quat_conj(q_fee), q_tip_f)
    else:
        ee_tip = np.zeros((len(v), 3))
        q_ee_tip = np.tile([1.0, 0.0, 0.0, 0.0], (len(v), 1))
    p_tip = v[:, _P_EE] + _rotate(q_ee, ee_tip)
    q_tip = quat_mul(q_ee, q_ee_tip)
    # the wrench the tool exerts, its torque about the tip
    p_k = v[:, _P_EE] + _rotate(q_ee, v[:, _P_EEK])
    force = frames.wrench_sign * v[:, _FORCE]
    torque = frames.wrench_sign * v[:, _TORQUE] + np.cross(p_k - p_tip, force)
    # into the task frame
    task = np.asarray(frames.task_pose, float)
    q_task_inv = quat_conj(task[3:] / np.linalg.norm(task[3:]))
    position = _rotate(q_task_inv, p_tip - task[None, :3])
    quat = quat_sign_continuous(quat_mul(q_task_inv, q_tip))
    wrench = np.column_stack((_rotate(q_task_inv, force), _rotate(q_task_inv, torque)))

    if warn is not None:
        spans = _stopped_spans(v[:, _MODE], t_msg)
        if spans:
            warn(
                f"{src}: the robot was stopped in the demonstration ({', '.join(spans)}); what "
                "it recorded there is not a demonstration"
            )
    n = math.floor(t_msg[-1] * rate_hz + 1e-9) + 1
    t: FloatArray = np.arange(n, dtype=np.float64) / rate_hz
    return Demonstration(
        source=f"{path} (franka_ros2 robot state {state_topic})",
        t=t,
        position=interp_rows(t, t_msg, position),
        quaternion=quat_slerp(t, t_msg, quat),
        wrench=interp_rows(t, t_msg, wrench),
        scene=None,
        tool=None,
        meta={
            "frame_id": "task (from franka_ros2's base frame by --task-pose)",
            "state_messages": series.count,
            "task_pose": [float(x) for x in task],
            "franka_wrench": "exerted" if frames.wrench_sign > 0 else "on-robot",
        },
    )
