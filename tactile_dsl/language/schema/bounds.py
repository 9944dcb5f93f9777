"""The range each number of a skill can have on a Panda, with its unit and the reason for it.

One :class:`Bound` per kind of quantity; the schema's field types check a number written in the
file against it (:mod:`~tactile_dsl.language.schema.types`), the compiler checks a value that
reaches the field through a ``$name`` reference against the same one
(:mod:`~tactile_dsl.language.resolve`), and each field's description states it. The bounds keep
every quantity finite and the tables and buffers sized by durations within a stated budget
(the compiler's :data:`~tactile_dsl.compiled.MOTION_TABLE_BUDGET_BYTES`), so that nothing the
schema lets through overflows or allocates without limit. A value inside its range can still be
implausible (a force pulling the tool away from the part); the compiler warns about those.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ...errors import number_text
from ...panda_limits import (
    CARTESIAN_REFLEX_TORQUE_NM,
    MAX_ANGULAR_SPEED_RAD_S,
    MAX_PAYLOAD_KG,
    MAX_TRANSLATIONAL_SPEED_M_S,
)

__all__ = [
    "ALPHA",
    "ANGLE_RAD",
    "ANGULAR_VELOCITY_RAD_S",
    "APPROACH_DISTANCE_M",
    "AXIS",
    "BIN_M",
    "DAMPING_RATIO",
    "DAMPING_ROTATION",
    "DAMPING_TRANSLATION",
    "DELTA_FRC_M",
    "DISPLACEMENT_M",
    "DMP_SCALE",
    "DMP_WEIGHT",
    "DURATION_S",
    "FORCE_KD_S",
    "FORCE_KI",
    "FORCE_KP",
    "FORCE_N",
    "HOLD_S",
    "INERTIA_KG_M2",
    "MASS_KG",
    "MIN_DURATION_S",
    "MOMENT_NM",
    "NULLSPACE_STIFFNESS",
    "ORIENTATION_TOLERANCE_RAD",
    "POSITION_M",
    "POSITION_TOLERANCE_M",
    "QUATERNION_ELEMENT",
    "REFLEX_FORCE_N",
    "SPEED_ANGULAR",
    "SPEED_TRANSLATION",
    "STIFFNESS_OMEGA",
    "STIFFNESS_ROTATION",
    "STIFFNESS_TRANSLATION",
    "SUCCESS_VALUE",
    "TIMEOUT_S",
    "TOOL_OFFSET_M",
    "TURN_RAD",
    "UNBOUNDED",
    "VELOCITY_M_S",
    "WRENCH_COMPONENT",
    "Bound",
]


def _endpoint(x: float) -> str:
    """A bound's end as messages show it: ±2π as 6.28319, not 6.283185307179586."""
    text = number_text(x)
    return f"{x:.6g}" if len(text) > 10 and "e" not in text else text


@dataclass(frozen=True, slots=True)
class Bound:
    """The closed range [low, high] (open at an end where ``low_open``/``high_open``) in
    ``unit`` ('' for a dimensionless number), and ``why``, the reason a Panda skill's value
    lies in it (one clause, shown in the field's description and with a value above it)."""

    low: float
    high: float
    unit: str
    why: str
    low_open: bool = False
    high_open: bool = False

    def holds(self, x: float) -> bool:
        if not math.isfinite(x):
            return False
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below

    @property
    def interval(self) -> str:
        """E.g. '(0, 600] s'."""
        lo = "(" if self.low_open else "["
        hi = ")" if self.high_open else "]"
        text = f"{lo}{_endpoint(self.low)}, {_endpoint(self.high)}{hi}"
        return f"{text} {self.unit}" if self.unit else text

    def problem(self, x: float, shown: str) -> str | None:
        """Why ``x`` (written as ``shown``) is out of range, or None."""
        if not math.isfinite(x):
            return f"must be a finite number, got {shown}"
        if self.holds(x):
            return None
        if x > self.high and self.why:
            return f"must lie in {self.interval} ({self.why}), got {shown}"
        return f"must lie in {self.interval}, got {shown}"

    def describe(self) -> str:
        """The sentence a field's description ends with."""
        return f"Range {self.interval}: {self.why}." if self.why else f"Range {self.interval}."

    def json_schema(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "number"}
        if math.isfinite(self.low):
            out["exclusiveMinimum" if self.low_open else "minimum"] = self.low
        if math.isfinite(self.high):
            out["exclusiveMaximum" if self.high_open else "maximum"] = self.high
        return out


_ONE_CYCLE = "the robot's 1 ms control period"

UNBOUNDED = Bound(-math.inf, math.inf, "", "")  # finite, nothing more (θ entries: each use checks)

DURATION_S = Bound(
    0.05,
    600.0,
    "s",
    "at least 50 control periods, for the DMP to have a shape; at most ten minutes, far "
    "beyond any disassembly stroke, each second of it about 1 MB of tables",
)
TIMEOUT_S = Bound(
    0.0,
    3600.0,
    "s",
    "at most an hour: a run records 1000 rows a second, about 1.2 GB an hour",
    low_open=True,
)
MIN_DURATION_S = Bound(
    0.0, 1.0, "s", "a contact loss confirmed over more than a second is no reaction", True
)
POSITION_TOLERANCE_M = Bound(0.0, 0.1, "m", "a tolerance wider than 10 cm is no arrival", True)
ORIENTATION_TOLERANCE_RAD = Bound(0.0, math.pi, "rad", "π is any orientation", True)
FORCE_N = Bound(0.0, 100.0, "N", "the most limits.reflex_force allows", True)
REFLEX_FORCE_N = Bound(
    0.0, 100.0, "N", "a bound of ours, not Franka's, against typing mistakes", True
)
WRENCH_COMPONENT = Bound(
    -100.0,
    100.0,
    "N or Nm",
    "a force beyond the 100 N ceiling of limits.reflex_force, a torque beyond "
    f"the Panda's {CARTESIAN_REFLEX_TORQUE_NM:g} Nm reflex, is never applied",
)
POSITION_M = Bound(
    -2.0,
    2.0,
    "m",
    "a point of the task frame more than twice the Panda's 0.855 m reach away is a typing mistake",
)
TOOL_OFFSET_M = Bound(
    -1.0, 1.0, "m", "a tool reaching more than 1 m from the flange cannot be carried in contact"
)
AXIS = Bound(-1e3, 1e3, "", "a direction, normalised by the compiler")
QUATERNION_ELEMENT = Bound(-1.001, 1.001, "", "a unit quaternion's elements lie in [-1, 1]")
ANGLE_RAD = Bound(
    -2.0 * math.pi,
    2.0 * math.pi,
    "rad",
    "no joint of the Panda turns further than a full turn (joint 7 spans 5.8 rad)",
)
MASS_KG = Bound(0.0, MAX_PAYLOAD_KG, "kg", f"the Panda's payload is {MAX_PAYLOAD_KG:g} kg")
INERTIA_KG_M2 = Bound(0.0, 3.0, "kg m²", "the payload, 3 kg, at 1 m")
STIFFNESS_TRANSLATION = Bound(
    0.0,
    1e5,
    "N/m",
    "1 mm of position error would ask for 100 N, the most limits.reflex_force allows",
    low_open=True,
)
STIFFNESS_OMEGA = Bound(
    0.0, 1e5, "N/m", "1 mm from x_zf would ask for 100 N, the most limits.reflex_force allows"
)
STIFFNESS_ROTATION = Bound(
    0.0,
    100.0 * CARTESIAN_REFLEX_TORQUE_NM,
    "Nm/rad",
    f"0.01 rad of orientation error would ask for {CARTESIAN_REFLEX_TORQUE_NM:g} Nm, the "
    "Panda's Cartesian torque reflex",
    low_open=True,
)
NULLSPACE_STIFFNESS = Bound(
    0.0,
    200.0,
    "Nm/rad",
    "0.06 rad from the posture would ask for 12 Nm, the wrist joints' torque limit",
    low_open=True,
)
DAMPING_RATIO = Bound(
    0.0,
    10.0,
    "",
    "beyond 10 the arm creeps after its target, and the damping torque nears what "
    f"{_ONE_CYCLE} integrates stably",
    low_open=True,
)
DAMPING_TRANSLATION = Bound(
    0.0,
    2000.0,
    "Ns/m",
    "D·T/Λ stays below 2 for the Panda's lightest Cartesian inertia, about 1 kg, and "
    f"{_ONE_CYCLE} T",
    low_open=True,
)
DAMPING_ROTATION = Bound(
    0.0,
    50.0,
    "Nms/rad",
    "D·T/I stays below 2 for the wrist's rotational inertia, about 0.025 kg m²",
    low_open=True,
)
FORCE_KP = Bound(
    0.0, 10.0, "", "a 1 N error asking for 10 N more makes the force loop ring on a stiff contact"
)
FORCE_KI = Bound(0.0, 1000.0, "1/s", "the integral's time constant stays above one control period")
FORCE_KD_S = Bound(0.0, 1.0, "s", "a derivative gain of a second amplifies the wrench's noise")
DELTA_FRC_M = Bound(
    0.0, 0.5, "m", "a fade over more than 50 cm keeps force control on far off the part", True
)
SPEED_TRANSLATION = Bound(
    0.0,
    MAX_TRANSLATIONAL_SPEED_M_S,
    "m/s",
    f"the Panda's end effector: {MAX_TRANSLATIONAL_SPEED_M_S:g} m/s",
    low_open=True,
)
APPROACH_DISTANCE_M = Bound(
    0.0, 0.2, "m", "a guard over more than 20 cm is a slow motion, not an approach"
)
SPEED_ANGULAR = Bound(
    0.0,
    MAX_ANGULAR_SPEED_RAD_S,
    "rad/s",
    f"the Panda's end effector: {MAX_ANGULAR_SPEED_RAD_S:g} rad/s",
    low_open=True,
)
VELOCITY_M_S = Bound(
    -MAX_TRANSLATIONAL_SPEED_M_S,
    MAX_TRANSLATIONAL_SPEED_M_S,
    "m/s",
    f"the Panda's end effector: {MAX_TRANSLATIONAL_SPEED_M_S:g} m/s",
)
ANGULAR_VELOCITY_RAD_S = Bound(
    -MAX_ANGULAR_SPEED_RAD_S,
    MAX_ANGULAR_SPEED_RAD_S,
    "rad/s",
    f"the Panda's end effector: {MAX_ANGULAR_SPEED_RAD_S:g} rad/s",
)
ALPHA = Bound(0.0, 1000.0, "", "the DMP's gains, with durations of at least 0.05 s", True)
DMP_WEIGHT = Bound(
    -1e12,
    1e12,
    "",
    "a guard of finiteness only: a fit's weights reach 1e6 where an axis's fixed scale of 1 mm "
    "divides them and the phase near the end of a segment multiplies them",
)
DMP_SCALE = Bound(0.0, 10.0, "m or rad", "a motion's extent", True)
SUCCESS_VALUE = Bound(0.0, 1e6, "", "", True)  # in the metric's unit

# the sensed success criteria (language/criteria)
DISPLACEMENT_M = Bound(
    0.0, 2.0, "m", "the Panda's reach is 0.855 m: a longer displacement is a typing mistake", True
)
HOLD_S = Bound(0.0, 600.0, "s", "a force held for more than ten minutes is no disassembly step")
TURN_RAD = Bound(
    0.0, 1000.0, "rad", "over 150 turns: a screw of ours turns out in a few", low_open=True
)
MOMENT_NM = Bound(
    0.0,
    CARTESIAN_REFLEX_TORQUE_NM,
    "Nm",
    f"the Panda's {CARTESIAN_REFLEX_TORQUE_NM:g} Nm Cartesian torque reflex stops it first",
    low_open=True,
)
BIN_M = Bound(
    0.0, 0.1, "m", "bins over 10 cm say nothing about a line's every point", low_open=True
)
