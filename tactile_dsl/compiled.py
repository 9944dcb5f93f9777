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

import abc
import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt

__all__ = [
    "MOTION_TABLE_BUDGET_BYTES",
    "MOTION_TABLE_BYTES_PER_S",
    "CheckContext",
    "CompiledLimits",
    "CompiledPrimitive",
    "CompiledSkill",
    "CompiledTransition",
    "Condition",
    "ControllerGains",
    "Criterion",
    "CriterionState",
    "DmpParams",
    "ForceProfile",
    "MotionPolicy",
    "PrimitiveKind",
    "RepeatBlock",
    "Target",
    "ToolModel",
    "TruthCheck",
]

FloatArray = npt.NDArray[np.float64]

# The runner tabulates each primitive's motion once, for its duration and as long again while
# the DMP settles, at the 1 kHz control rate: at most this many bytes per second of a
# primitive's duration (the motion module's tests hold its tables to it) ...
MOTION_TABLE_BYTES_PER_S = 1.25e6
# ... and the compiler refuses a skill whose primitives' tables together would take more.
MOTION_TABLE_BUDGET_BYTES = 2**30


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
    'stiffness': f_d = Ω (x_zf − x) of eq. 8 at the measured position x, task frame, its
    magnitude at most ``max_force``, active in contact (eq. 9)."""

    mode: Literal["none", "wrench", "stiffness"]
    wrench: FloatArray  # (6,) [N, Nm] in frame; zeros unless mode == 'wrench'
    frame: Literal["task", "tool"]
    stiffness: FloatArray  # (3,) Ω diagonal [N/m]; zeros unless mode == 'stiffness'
    zero_force_position: FloatArray  # (3,) x_zf, task frame axes [m]
    max_force: float = math.inf  # the most |f_d| of eq. 8 [N] (inf: unbounded)
    # x_zf from the task frame's origin, or from the skill's first contact (x0 of its first P2)
    zero_force_from: Literal["task", "first_contact"] = "task"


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


@dataclass(slots=True)
class CheckContext:
    """What a condition's run-time check reads at one control step: plain floats and arrays.

    The blending owns one context per run and updates it in place every step (``tau``, ``t``,
    ``x``, ``quat``, ``wrench``, ``force``, ``force_error``, ``in_contact``, ``success``) and at
    each activation (``duration``, ``goal_position``, ``goal_quaternion``); conditions and the
    success criterion only read it. Arrays are references to the loop's own buffers, valid for
    the step they are read in. World frame; ``task_position`` and ``task_rotation`` are the task
    frame the policy was given (the perceived one: what a robot knows of the workpiece).
    Everything here is what the robot measures: no scene's ground truth enters it.
    """

    tau: float = 0.0  # time since the active primitive's activation [s]
    t: float = 0.0  # time since the skill's start [s]
    duration: float = 0.0  # λ of the active primitive's motion [s]
    x: FloatArray = field(default_factory=lambda: np.zeros(3))  # (3,) tool-tip position [m]
    quat: FloatArray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))  # (4,)
    wrench: FloatArray = field(default_factory=lambda: np.zeros(6))  # (6,) exerted [N, Nm]
    force: float = 0.0  # |wrench[:3]| [N]
    force_error: float = 0.0  # f̃ along the force direction, the controller's (eq. 14) [N]
    in_contact: bool = False  # eq. 9's switch: the measured force says contact
    goal_position: FloatArray = field(default_factory=lambda: np.zeros(3))  # (3,) g [m]
    goal_quaternion: FloatArray = field(  # (4,) g's orientation (w, x, y, z)
        default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0])
    )
    task_position: FloatArray = field(default_factory=lambda: np.zeros(3))  # (3,) origin [m]
    task_rotation: FloatArray = field(default_factory=lambda: np.eye(3))  # (3, 3) task -> world
    success: bool = False  # the skill's sensed success criterion holds (updated before checks)


class Condition(abc.ABC):
    """A transition's condition as the blending checks it every control step.

    A subclass is a frozen dataclass of the compiled parameters (named by ``when``, the key of
    the skill file). Run-time state, when a condition needs some, is a separate object made by
    :meth:`new_state` once per run and reset by :meth:`reset` at every activation of the
    primitive, so that one compiled skill can be run any number of times. :meth:`holds` runs
    at 1 kHz: it reads the context and its state with scalar arithmetic and allocates no array.
    """

    __slots__ = ()
    when: ClassVar[str]

    def new_state(self) -> Any:
        """The mutable run-time state this condition needs (None: it needs none)."""
        return None

    def reset(self, state: Any, ctx: CheckContext) -> None:
        """Prepare ``state`` at the activation of the primitive (``ctx`` holds its goal).
        Default: nothing to prepare."""
        return None

    @abc.abstractmethod
    def holds(self, ctx: CheckContext, state: Any) -> bool:
        """Whether the transition fires at this step."""

    def lost_below(self) -> float | None:
        """The contact force [N] below which this condition counts contact as lost, for eq.
        (9)'s switch of the primitive's force (None: it does not judge contact)."""
        return None

    @abc.abstractmethod
    def describe(self) -> str:
        """One line for ``tskill show`` and the Mermaid diagram, units stated."""


class CriterionState:
    """A success criterion's run-time state: whether it holds (latched: once the skill has
    achieved it, it stays achieved) and its progress ``value`` [the criterion's unit], the
    best it reached so far. Subclasses add preallocated fields of their own."""

    __slots__ = ("holds", "value")

    def __init__(self) -> None:
        self.holds = False
        self.value = -math.inf


class Criterion(abc.ABC):
    """A skill's success criterion, decided from what the robot measures (the tip pose in the
    perceived task frame, the estimated wrench, the contact switch of eq. 9), never from a
    scene's ground truth.

    A subclass is a frozen dataclass of the compiled parameters, keyed by ``kind``. Its state
    is made once per run by :meth:`new_state`, prepared by :meth:`reset` at the skill's start
    and advanced by :meth:`update` once per control cycle, before the transitions are checked:
    :meth:`update` runs at 1 kHz with scalar arithmetic on preallocated state and allocates no
    array. ``unit`` is the unit of ``state.value`` and of :attr:`target`.
    """

    __slots__ = ()
    kind: ClassVar[str]
    unit: ClassVar[str]

    @abc.abstractmethod
    def new_state(self) -> CriterionState:
        """The run-time state, its arrays preallocated."""

    @abc.abstractmethod
    def reset(self, state: Any, ctx: CheckContext) -> None:
        """Prepare ``state`` (made by :meth:`new_state`) at the skill's start (``ctx`` holds
        the start pose and the task frame)."""

    @abc.abstractmethod
    def update(self, state: Any, ctx: CheckContext) -> bool:
        """Advance ``state`` by this cycle's measurements; returns ``state.holds``."""

    @property
    @abc.abstractmethod
    def target(self) -> float:
        """The value ``state.value`` must reach [unit] (for progress reports)."""

    @abc.abstractmethod
    def describe(self) -> str:
        """One line for ``tskill show`` and the summary, units stated."""


@dataclass(frozen=True, slots=True)
class Target:
    """Where a transition leads. 'primitive': run ``index`` next; 'repeat': the end of the
    repeated block (repeat it unless the success criterion holds or the count is used up);
    'end': the skill is over (success is then judged by the criterion, or is the primitives
    completing when the skill has none); 'fail': abort."""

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
    contact_loss: bool  # eq. 20, Alg. 1 line 10: a contact loss, the P1 target repeated
    implicit: bool  # added by the compiler (a default), not written in the file
    # after a contact loss: g <- the last pose in contact (Alg. 1 line 10); False: the
    # repeated P1 aims at its own goal, as written
    resume_at_contact: bool = True

    @property
    def name(self) -> str:
        """The condition's key in the skill file (``when``)."""
        return self.condition.when


@dataclass(frozen=True, slots=True)
class ApproachGuard:
    """A P1's guarded approach: at most ``speed`` [m/s] within ``distance`` [m] of the goal."""

    speed: float
    distance: float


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
    approach: ApproachGuard | None = None  # establish_contact only


@dataclass(frozen=True, slots=True)
class RepeatBlock:
    first: int  # index of the block's first primitive
    last: int  # index of its last primitive
    max_count: int  # most executions of the block
    after_success: int = 0  # executions once the success criterion holds (beyond max_count)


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
class TruthCheck:
    """The simulation's check of the sensing: the scene's ground-truth metric against a
    threshold. Reported beside the sensed verdict; never read by the policy."""

    metric: str  # task-state quantity the scene reports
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
    # sensed: what the policy (transitions, the repeat block) reads; None: success is the
    # primitives completing (the last ends without a fail)
    success: Criterion | None
    scene: str | None  # simulated scene the skill is meant for
    scene_settings: Mapping[str, float]  # its settings (overridable by the runner)
    plant: str | None = None  # the plant its simulation names (None: the runner's default)
    check: TruthCheck | None = None  # the simulation's ground-truth check of the sensing

    def primitive(self, primitive_id: str) -> CompiledPrimitive:
        for p in self.primitives:
            if p.id == primitive_id:
                return p
        raise KeyError(primitive_id)
