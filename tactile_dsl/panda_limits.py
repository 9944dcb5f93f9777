"""The Franka Emika Panda's published limits, as the skill language and controllers use them.

Values from Franka's documentation and the franka_ros / libfranka sources (summarised in the
project's ``shared/FRANKA_LIMITS.md``). Arrays are (7,) over joints 1..7.
"""

from __future__ import annotations

from typing import Final

__all__ = [
    "CARTESIAN_REFLEX_FORCE_N",
    "CARTESIAN_REFLEX_TORQUE_NM",
    "CONTROL_PERIOD_S",
    "CONTROL_RATE_HZ",
    "JOINT_REFLEX_TORQUE_NM",
    "MAX_ANGULAR_SPEED_RAD_S",
    "MAX_PAYLOAD_KG",
    "MAX_TORQUE_RATE_NM_S",
    "MAX_TRANSLATIONAL_SPEED_M_S",
    "Q_MAX_RAD",
    "Q_MIN_RAD",
    "TAU_MAX_NM",
    "VELOCITY_MAX_RAD_S",
]

CONTROL_PERIOD_S: Final = 1e-3  # libfranka kDeltaT [s]: the period of every control loop
CONTROL_RATE_HZ: Final = 1000.0  # 1 / CONTROL_PERIOD_S [Hz] (exactly, in floating point)
TAU_MAX_NM: Final = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)  # [Nm]
MAX_TORQUE_RATE_NM_S: Final = 1000.0  # kMaxTorqueRate [Nm/s], i.e. 1 Nm per 1 ms cycle
VELOCITY_MAX_RAD_S: Final = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)  # [rad/s]
Q_MIN_RAD: Final = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)  # [rad]
Q_MAX_RAD: Final = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)  # [rad]
MAX_TRANSLATIONAL_SPEED_M_S: Final = 1.7  # end effector [m/s]
MAX_ANGULAR_SPEED_RAD_S: Final = 2.5  # end effector [rad/s]
MAX_PAYLOAD_KG: Final = 3.0  # Panda datasheet payload [kg]
# franka_control's default collision (reflex) thresholds, upper values
JOINT_REFLEX_TORQUE_NM: Final = (20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0)  # [Nm]
CARTESIAN_REFLEX_FORCE_N: Final = 20.0  # per axis [N]
CARTESIAN_REFLEX_TORQUE_NM: Final = 25.0  # per axis [Nm]
