"""The compiled policy: what the compiler makes of a skill file and the only thing a runner runs.

Frozen dataclasses holding read-only numpy arrays, with every default filled in, every θ
reference resolved and every transition target an index. No pydantic object crosses into here.

Notation (the seed document's): x0 start pose and g goal of a DMP (eqs. 3–7); f_d desired
wrench; Ω virtual stiffness and x_zf zero-force point (eq. 8); K_C, D_C Cartesian stiffness and
damping (eq. 11); k_p, k_i, k_d force PID gains (eq. 14); δ_frc the shaping width (eq. 16);
μ the blending weight of eq. 17 (1: primitive succeeded, 0: repeat). Units SI, quaternions
(w, x, y, z), vectors in the frame named beside them.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

__all__ = [
    "ArrivedCondition",
    "CompiledLimits",
    "CompiledPrimitive",
    "CompiledSkill",
    "CompiledTransition",
    "CompletedCondition",
    "Condition",
    "ContactLostCondition",
    "ControllerGains",
    "DmpParams",
    "ForceAboveCondition",
    "ForceProfile",
    "MotionPolicy",
    "PrimitiveKind",
    "RepeatBlock",
    "SuccessCondition",
    "SuccessSpec",
    "Target",
    "TimeoutCondition",
    "ToolModel",
]

FloatArray = npt.NDArray[np.float64]


def frozen_array(values: object, shape: tuple[int, ...] | None = None) -> FloatArray:
    """A read-only float64 copy of ``values`` (optionally checked against ``shape``)."""
    a = np.array(values, dtype=np.float64)
    if shape is not None and a.shape != shape:
        raise ValueError(f"expected shape {shape}, got {a.shape}")
    a.flags.writeable = False
    return a


class PrimitiveKind(enum.Enum):
    """The taxonomy of §4.1."""

    ESTABLISH_CONTACT = "establish_contact"
    APPLY_FORCE = "apply_force"
    BREAK_CONTACT = "break_contact"

    @property
    def symbol(self) -> str:
        return {"establish_contact": "P1", "apply_force": "P2", "break_contact": "P3"}[self.value]


@dataclass(frozen=True, slots=True)
class ToolModel:
    name: str
    tip_position: FloatArray  # (3,) flange frame [m]
    tip_orientation: FloatArray  # (4,) flange -> tip, (w, x, y, z)
    mass: float  # [kg]
    center_of_mass: FloatArray  # (3,) flange frame [m]
    inertia: FloatArray  # (3,) principal moments about the COM, flange axes [kg m^2]


@dataclass(frozen=True, slots=True)
class DmpParams:
    n_basis: int  # N of eq. 6
    alpha_z: float  # eq. 3
    beta_z: float  # eq. 3
    alpha_s: float  # eq. 5
    integration: Literal["euler", "rk4"]
    weights_position: FloatArray | None  # (3, N) or None: minimum-jerk shape
    weights_orientation: FloatArray | None  # (3, N) or None: minimum-jerk shape
    scale_position: FloatArray | None = None  # (3,) fixed forcing scales [m], NaN: eq. 6
    scale_orientation: FloatArray | None = None  # (3,) fixed forcing scales [rad], NaN: eq. 6


@dataclass(frozen=True, slots=True)
class MotionPolicy:
    """The DMP of a primitive. ``mode`` 'goal': g is absolute in the task frame; 'offset': g is
    x0 composed with the offset, expressed in ``frame`` at the start of the primitive."""

    mode: Literal["goal", "offset"]
    duration: float  # λ [s]
    position: FloatArray | None  # (3,) [m]; goal: task frame (None keeps x0); offset: in frame
    orientation: FloatArray | None  # (4,) (w,x,y,z) goal orientation in the task frame, or None
    rotation: FloatArray | None  # (3,) offset rotation vector axis·angle in frame [rad], or None
    frame: Literal["task", "tool"]  # frame of an offset (a goal is always in the task frame)
    dmp: DmpParams


@dataclass(frozen=True, slots=True)
class ForceProfile:
    """f_d of a primitive. 'none': pure impedance; 'wrench': constant f_d in ``frame``;
    'stiffness': f_d = Ω (x_zf − x_d) of eq. 8, task frame, active in contact (eq. 9)."""

    mode: Literal["none", "wrench", "stiffness"]
    wrench: FloatArray  # (6,) [N, Nm] in frame; zeros unless mode == 'wrench'
    frame: Literal["task", "tool"]
    stiffness: FloatArray  # (3,) Ω diagonal [N/m]; zeros unless mode == 'stiffness'
    zero_force_position: FloatArray  # (3,) x_zf, task frame [m]


@dataclass(frozen=True, slots=True)
class ControllerGains:
    stiffness: FloatArray  # (6,) K_C diagonal: [N/m]*3, [Nm/rad]*3
    damping_ratio: float | None  # ζ, when D_C is derived from the Cartesian inertia
    damping: FloatArray | None  # (6,) D_C diagonal [Ns/m]*3, [Nms/rad]*3, when given directly
    nullspace_stiffness: float  # [Nm/rad]
    kp: float  # [-]
    ki: float  # [1/s]
    kd: float  # [s]
    integral_limit: float  # [N]
    delta_frc: float  # δ_frc of eq. 16 [m]


@dataclass(frozen=True, slots=True)
class ArrivedCondition:
    position_tolerance: float  # [m]
    orientation_tolerance: float  # [rad]


@dataclass(frozen=True, slots=True)
class CompletedCondition:
    force_tolerance: float | None  # [N]


@dataclass(frozen=True, slots=True)
class ForceAboveCondition:
    threshold: float  # [N]
    axis: FloatArray | None  # (3,) unit, task frame; None: magnitude


@dataclass(frozen=True, slots=True)
class ContactLostCondition:
    force_below: float  # [N]
    min_duration: float  # [s]


@dataclass(frozen=True, slots=True)
class TimeoutCondition:
    after: float  # [s]


@dataclass(frozen=True, slots=True)
class SuccessCondition:
    pass


Condition = (
    ArrivedCondition
    | CompletedCondition
    | ForceAboveCondition
    | ContactLostCondition
    | TimeoutCondition
    | SuccessCondition
)

CONDITION_NAMES: Mapping[type, str] = {
    ArrivedCondition: "arrived",
    CompletedCondition: "completed",
    ForceAboveCondition: "force_above",
    ContactLostCondition: "contact_lost",
    TimeoutCondition: "timeout",
    SuccessCondition: "success",
}


@dataclass(frozen=True, slots=True)
class Target:
    """Where a transition leads. 'primitive': run ``index`` next; 'repeat': the end of the
    repeated block (repeat it unless the success criterion holds or the count is used up);
    'end': the skill is over (success is then judged by the criterion); 'fail': abort."""

    kind: Literal["primitive", "repeat", "end", "fail"]
    index: int = -1

    def describe(self, primitives: tuple[CompiledPrimitive, ...]) -> str:
        if self.kind == "primitive":
            return primitives[self.index].id
        return self.kind


@dataclass(frozen=True, slots=True)
class CompiledTransition:
    condition: Condition
    target: Target
    mu: int  # eq. 17/20: 1 the primitive succeeded, 0 it is to be repeated
    reset_goal_to_contact: bool  # Alg. 1 line 10: g <- the last pose in contact
    implicit: bool  # added by the compiler (a default), not written in the file

    @property
    def name(self) -> str:
        return CONDITION_NAMES[type(self.condition)]


@dataclass(frozen=True, slots=True)
class CompiledPrimitive:
    index: int
    id: str
    kind: PrimitiveKind
    description: str
    motion: MotionPolicy
    force: ForceProfile
    gains: ControllerGains
    transitions: tuple[CompiledTransition, ...]  # checked in order, every control step


@dataclass(frozen=True, slots=True)
class RepeatBlock:
    first: int  # index of the block's first primitive
    last: int  # index of its last primitive
    max_count: int  # most executions of the block


@dataclass(frozen=True, slots=True)
class CompiledLimits:
    max_contact_force: float  # [N]
    max_tool_speed: float  # [m/s]
    max_tool_angular_speed: float  # [rad/s]
    workspace_min: FloatArray  # (3,) task frame [m]
    workspace_max: FloatArray  # (3,) task frame [m]
    timeout: float  # [s]
    reflex_force: float  # [N]


@dataclass(frozen=True, slots=True)
class SuccessSpec:
    metric: str  # task-state quantity the backend reports
    unit: str
    at_least: float  # [unit]


@dataclass(frozen=True, slots=True)
class CompiledSkill:
    name: str
    version: str
    description: str
    robot: str
    source_path: str
    source_sha256: str  # of the file's bytes, with the overrides applied listed below
    overrides: Mapping[str, float | tuple[float, ...]]  # θ values set from the command line
    task_frame: str
    task_frame_description: str
    tool: ToolModel
    params: Mapping[str, float | tuple[float, ...]]  # θ, resolved (read-only mapping)
    primitives: tuple[CompiledPrimitive, ...]
    repeat: RepeatBlock | None
    limits: CompiledLimits
    success: SuccessSpec
    scene: str | None  # simulated scene the skill is meant for
    scene_settings: Mapping[str, float]  # its settings (overridable by the runner)

    def primitive(self, primitive_id: str) -> CompiledPrimitive:
        for p in self.primitives:
            if p.id == primitive_id:
                return p
        raise KeyError(primitive_id)
