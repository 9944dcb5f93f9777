"""The skill file's models: the user-facing form of the seed document's framework.

A skill is the primitive taxonomy of §4.1 (P1 ``establish_contact``, P2 ``apply_force``, P3
``break_contact``), each primitive a DMP for motion (eqs. 3–7) plus, for P2, a force profile
(a desired wrench, or the virtual stiffness Ω of eq. 8 with its zero-force point x_zf), the
force/impedance gains of eqs. 11–16, and transitions (Alg. 1, eq. 20). The parameter server
θ of Alg. 1 line 2 and eq. 19 is ``params``; fields reference its entries as ``$name``.

Every model is strict (unknown fields are errors) and every field states its unit. Positions
and orientations of goals are in the *task frame*, a frame attached to the workpiece whose pose
the backend supplies, as perception would. Quaternions are (w, x, y, z).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    StringConstraints,
    Tag,
    WithJsonSchema,
)
from pydantic_core import PydanticCustomError

from ...plant import PLANTS
from ...scene_catalog import SCENE_NAMES, SUCCESS_METRICS
from .bounds import (
    ALPHA,
    ANGLE_RAD,
    APPROACH_DISTANCE_M,
    BIN_M,
    DAMPING_RATIO,
    DAMPING_ROTATION,
    DAMPING_TRANSLATION,
    DELTA_FRC_M,
    DISPLACEMENT_M,
    DMP_SCALE,
    DMP_WEIGHT,
    DURATION_S,
    FORCE_KD_S,
    FORCE_KI,
    FORCE_KP,
    FORCE_N,
    HOLD_S,
    INERTIA_KG_M2,
    MASS_KG,
    MIN_DURATION_S,
    MOMENT_NM,
    NULLSPACE_STIFFNESS,
    ORIENTATION_TOLERANCE_RAD,
    POSITION_M,
    POSITION_TOLERANCE_M,
    REFLEX_FORCE_N,
    SPEED_ANGULAR,
    SPEED_TRANSLATION,
    STIFFNESS_OMEGA,
    STIFFNESS_ROTATION,
    STIFFNESS_TRANSLATION,
    SUCCESS_VALUE,
    TIMEOUT_S,
    TOOL_OFFSET_M,
    TURN_RAD,
    WRENCH_COMPONENT,
    Bound,
)
from .types import (
    PARAM_NAME_PATTERN,
    Axis,
    Number,
    NumberOrVector3,
    ParamNumber,
    Quat,
    Scalar,
    Vector,
    VecValue,
)

__all__ = [
    "ApplyForce",
    "Approach",
    "Arrived",
    "AxisAngle",
    "BreakContact",
    "Completed",
    "ContactLost",
    "Damping",
    "DampingRatio",
    "Displacement",
    "DmpSettings",
    "DmpWeights",
    "EstablishContact",
    "ForceAbove",
    "ForceHeld",
    "ForcePid",
    "FreeTurn",
    "Gains",
    "GoalMotion",
    "Limits",
    "OffsetMotion",
    "Param",
    "PoseGoal",
    "PoseOffset",
    "PoseReached",
    "Primitive",
    "Repeat",
    "Simulation",
    "Skill",
    "Span",
    "Stiffness",
    "StiffnessForce",
    "SuccessCriterion",
    "SuccessReached",
    "TaskFrame",
    "Timeout",
    "Tool",
    "TruthCheck",
    "Workspace",
    "WrenchForce",
]

Identifier = Annotated[str, StringConstraints(pattern=r"^[a-z][a-z0-9_]*$", max_length=64)]
ParamName = Annotated[str, StringConstraints(pattern=PARAM_NAME_PATTERN, max_length=64)]
TargetName = Annotated[
    str,
    Field(
        description="Where to go when the condition holds: 'next' (the following primitive, or "
        "the repeat decision at the end of a repeated block), 'fail' (abort the skill), or the "
        "id of a later primitive (contact_lost may also name an earlier establish_contact)."
    ),
]
Frame = Literal["task", "tool"]

# numbers and vectors of the language, each with the bound of its quantity (schema.bounds)
Position = Annotated[VecValue, Vector(3, "[x, y, z]", POSITION_M)]
Wrench = Annotated[VecValue, Vector(6, "[fx, fy, fz, mx, my, mz]", WRENCH_COMPONENT)]
Omega = Annotated[VecValue, Vector(3, "[x, y, z]", STIFFNESS_OMEGA)]
ToolVector = Annotated[tuple[float, ...], Vector(3, "[x, y, z]", TOOL_OFFSET_M, refs=False)]
Inertia = Annotated[tuple[float, ...], Vector(3, "[x, y, z]", INERTIA_KG_M2, refs=False)]
Corner = Annotated[tuple[float, ...], Vector(3, "[x, y, z]", POSITION_M, refs=False)]
PerAxis = Scalar | tuple[Scalar, ...]  # one number for all three axes, or three
Weight = Annotated[float, Number(DMP_WEIGHT, refs=False)]
Scale = Annotated[float, Number(DMP_SCALE, refs=False)]


def _d(text: str, bound: Bound) -> str:
    """A field's description with its range and the reason for it."""
    return f"{text} {bound.describe()}"


# Defaults that the compiler fills in; written here so the field descriptions can state them.
DEFAULT_TRANSLATIONAL_STIFFNESS = 800.0  # [N/m]
DEFAULT_ROTATIONAL_STIFFNESS = 40.0  # [Nm/rad]
DEFAULT_DAMPING_RATIO = 1.0  # [-]
DEFAULT_NULLSPACE_STIFFNESS = 10.0  # [Nm/rad]
DEFAULT_FORCE_KP = 0.5  # [-]
DEFAULT_FORCE_KI = 5.0  # [1/s]
DEFAULT_FORCE_KD = 0.0  # [s]
DEFAULT_FORCE_INTEGRAL_LIMIT = 10.0  # [N]
DEFAULT_DELTA_FRC = 0.01  # [m]


class StrictModel(BaseModel):
    """Base of every model of the language: unknown fields are errors, values are frozen."""

    model_config = ConfigDict(
        extra="forbid", frozen=True, validate_default=False, strict=True, allow_inf_nan=False
    )


# --------------------------------------------------------------------------- parameters (θ)


class Param(StrictModel):
    """A θ parameter written out in full, with its meaning."""

    value: ParamNumber = Field(
        description="The value: a number, or a list of 3, 4 or 6 numbers (a position [m], a "
        "quaternion (w, x, y, z) or a wrench [N, Nm]). Units are those of the fields that use it."
    )
    description: str = Field("", description="What the parameter means, for the reader.")
    unit: str = Field("", description="The unit of the value, for the reader (e.g. 'N', 'm').")


def _param_tag(value: Any) -> str:
    return "full" if isinstance(value, dict | Param) else "short"


ParamEntry = Annotated[
    Annotated[Param, Tag("full")] | Annotated[ParamNumber, Tag("short")],
    Discriminator(_param_tag),
]

# --------------------------------------------------------------------------- geometry


class AxisAngle(StrictModel):
    """A rotation of ``angle`` about ``axis`` (normalised by the compiler)."""

    axis: Axis = Field(description="Rotation axis, in the frame of the enclosing field [-].")
    angle: Annotated[Scalar, Number(ANGLE_RAD)] = Field(
        description=_d("Rotation angle about the axis, right-handed [rad].", ANGLE_RAD)
    )


def _orientation_tag(value: Any) -> str:
    return "axis_angle" if isinstance(value, dict | AxisAngle) else "quaternion"


Orientation = Annotated[
    Annotated[Quat, Tag("quaternion")] | Annotated[AxisAngle, Tag("axis_angle")],
    Discriminator(_orientation_tag),
]


class PoseGoal(StrictModel):
    """An absolute goal g of the DMP, in the task frame. An omitted part keeps its start value."""

    position: Position | None = Field(
        None, description=_d("Goal position of the tool tip in the task frame [m].", POSITION_M)
    )
    orientation: Orientation | None = Field(
        None,
        description="Goal orientation of the tool-tip frame in the task frame: a unit "
        "quaternion [w, x, y, z] or {axis, angle} [rad].",
    )


class PoseOffset(StrictModel):
    """A goal relative to the primitive's start pose x0 (which the blending updates)."""

    translation: Position = Field(
        (0.0, 0.0, 0.0),
        description=_d("Translation from the start position, in `frame` [m].", POSITION_M),
    )
    rotation: Orientation | None = Field(
        None,
        description="Rotation from the start orientation, about axes of `frame`: {axis, angle} "
        "[rad] or a unit quaternion [w, x, y, z]. E.g. {axis: [0, 0, 1], angle: -2.6} with "
        "frame: tool turns about the tool axis.",
    )
    frame: Frame = Field(
        "task",
        description="Frame the offset is expressed in: 'task' (the workpiece) or 'tool' (the "
        "tool-tip frame at the start of the primitive).",
    )


# --------------------------------------------------------------------------- motion (DMP)


class DmpWeights(StrictModel):
    """Learned forcing-term weights ω_i of eq. 6, one row per degree of freedom. The forcing
    term of an axis is scaled by g − x0 (eq. 6), or by a fixed scale written beside the weights
    for an axis the demonstration did not displace (so that its shape is still replayed)."""

    position: list[list[Weight]] | None = Field(
        None, description="3 rows (x, y, z) of N weights each [m-scaled, dimensionless]."
    )
    orientation: list[list[Weight]] | None = Field(
        None, description="3 rows (rotation-vector components) of N weights each [-]."
    )
    position_scale: list[Scale | None] | None = Field(
        None,
        description="Per axis, a fixed forcing-term scale [m] instead of g − x0 (eq. 6), or "
        "null for eq. 6. Written by `tskill teach` for axes that return to their start.",
    )
    orientation_scale: list[Scale | None] | None = Field(
        None,
        description="Per rotation axis, a fixed forcing-term scale [rad] instead of eq. 6's, "
        "or null.",
    )


class DmpSettings(StrictModel):
    """Constants of the DMP (eqs. 3–7). Defaults are the literature's (Ijspeert et al. 2013)."""

    basis_functions: int = Field(
        25, ge=2, le=500, description="N, the number of radial basis functions ψ_i of eq. 7 [-]."
    )
    alpha_z: Annotated[float, Number(ALPHA, refs=False)] = Field(
        25.0, description=_d("α_z of eq. 3 [-]. Default 25.", ALPHA)
    )
    beta_z: Annotated[float, Number(ALPHA, refs=False)] | None = Field(
        None, description=_d("β_z of eq. 3 [-]. Default α_z/4 (critical damping).", ALPHA)
    )
    alpha_s: Annotated[float, Number(ALPHA, refs=False)] = Field(
        4.6,
        description=_d(
            "α_s of the phase eq. 5 [-]. Default 4.6: the phase decays to 1% over the duration λ.",
            ALPHA,
        ),
    )
    integration: Literal["euler", "rk4"] = Field(
        "euler", description="Integration of eqs. 3–5: 'euler' as in the seed, or 'rk4'."
    )
    weights: DmpWeights | None = Field(
        None,
        description="Learned weights (written by `tskill teach`). None: weights that give a "
        "minimum-jerk profile over the duration, so the motion takes `duration`.",
    )


class _MotionBase(StrictModel):
    duration: Annotated[Scalar, Number(DURATION_S)] = Field(
        description=_d(
            "Duration of the motion, the temporal scaling λ of eqs. 3–5 [s].", DURATION_S
        )
    )
    dmp: DmpSettings = Field(default_factory=DmpSettings, description="DMP constants.")


class GoalMotion(_MotionBase):
    """A DMP towards an absolute goal pose g in the task frame."""

    goal: PoseGoal = Field(description="The DMP goal g, in the task frame.")


class OffsetMotion(_MotionBase):
    """A DMP towards a goal given relative to the primitive's start pose x0."""

    offset: PoseOffset = Field(description="The DMP goal g as an offset from x0.")


def _motion_tag(value: Any) -> str | None:
    if isinstance(value, GoalMotion | OffsetMotion):
        return "goal" if isinstance(value, GoalMotion) else "offset"
    if not isinstance(value, dict):
        return None
    has_goal, has_offset = "goal" in value, "offset" in value
    if has_goal == has_offset:
        return None
    return "goal" if has_goal else "offset"


Motion = Annotated[
    Annotated[GoalMotion, Tag("goal")] | Annotated[OffsetMotion, Tag("offset")],
    Discriminator(
        _motion_tag,
        custom_error_type="motion_variant",
        custom_error_message="a motion takes exactly one of 'goal' (an absolute pose in the "
        "task frame) or 'offset' (relative to the start pose), plus 'duration'",
    ),
]

# --------------------------------------------------------------------------- force


class WrenchForce(StrictModel):
    """A desired wrench f_d, constant over the primitive (eqs. 13–15)."""

    wrench: Wrench = Field(
        description=_d(
            "Desired wrench the tool exerts on the workpiece, [fx, fy, fz] [N] and "
            "[mx, my, mz] [Nm], in `frame`; each component",
            WRENCH_COMPONENT,
        )
    )
    frame: Frame = Field("task", description="Frame of the wrench: 'task' or 'tool'.")


class StiffnessForce(StrictModel):
    """The virtual contact model of eq. 8: f_d = Ω (x_zf − x) at the measured tool position x,
    active in contact (eq. 9), its magnitude at most ``max_force`` where one is given."""

    stiffness: Omega = Field(
        description=_d(
            "Ω, the diagonal virtual stiffness along the task axes [N/m]; 0 leaves an axis "
            "without force.",
            STIFFNESS_OMEGA,
        )
    )
    zero_force_position: Position = Field(
        description=_d(
            "x_zf, the zero-force point in the task frame's axes [m]: the desired force grows "
            "as the tool (its measured position) is held away from it.",
            POSITION_M,
        )
    )
    zero_force_from: Literal["task", "first_contact"] = Field(
        "task",
        description="Where x_zf is measured from: 'task', the task frame's origin; "
        "'first_contact', where the skill's first establish-contact left the tool (x0 of the "
        "first apply-force, Alg. 1 line 8): the law presses from the surface as touched, not "
        "as perceived, and after a contact loss from the same place.",
    )
    max_force: Annotated[Scalar, Number(FORCE_N)] | None = Field(
        None,
        description=_d(
            "The most |f_d| the model asks for [N]: Ω (x_zf − x) is scaled down to this "
            "magnitude where it is larger (its direction kept). None: no bound but the limits'.",
            FORCE_N,
        ),
    )


def _force_tag(value: Any) -> str | None:
    if isinstance(value, WrenchForce | StiffnessForce):
        return "wrench" if isinstance(value, WrenchForce) else "stiffness"
    if not isinstance(value, dict):
        return None
    if "wrench" in value and "stiffness" not in value:
        return "wrench"
    if "stiffness" in value and "wrench" not in value:
        return "stiffness"
    return None


Force = Annotated[
    Annotated[WrenchForce, Tag("wrench")] | Annotated[StiffnessForce, Tag("stiffness")],
    Discriminator(
        _force_tag,
        custom_error_type="force_variant",
        custom_error_message="a force takes exactly one of 'wrench' (a desired wrench f_d) or "
        "'stiffness' with 'zero_force_position' (the model f = Ω(x_zf − x) of eq. 8)",
    ),
]

# --------------------------------------------------------------------------- gains


class Stiffness(StrictModel):
    """K_C of eq. 11; a number applies to all three axes."""

    translation: Annotated[PerAxis, NumberOrVector3(STIFFNESS_TRANSLATION)] | None = Field(
        None,
        description=_d(
            f"Translational stiffness [N/m]. Default {DEFAULT_TRANSLATIONAL_STIFFNESS:g}.",
            STIFFNESS_TRANSLATION,
        ),
    )
    rotation: Annotated[PerAxis, NumberOrVector3(STIFFNESS_ROTATION)] | None = Field(
        None,
        description=_d(
            f"Rotational stiffness [Nm/rad]. Default {DEFAULT_ROTATIONAL_STIFFNESS:g}.",
            STIFFNESS_ROTATION,
        ),
    )


class DampingRatio(StrictModel):
    """D_C of eq. 11 from a damping ratio ζ and the Cartesian inertia: D = 2ζ√(K Λ)."""

    ratio: Annotated[Scalar, Number(DAMPING_RATIO)] = Field(
        description=_d("Damping ratio ζ [-]; 1 is critical damping.", DAMPING_RATIO)
    )


class Damping(StrictModel):
    """D_C of eq. 11 given directly."""

    translation: Annotated[PerAxis, NumberOrVector3(DAMPING_TRANSLATION)] = Field(
        description=_d("Translational damping [Ns/m].", DAMPING_TRANSLATION)
    )
    rotation: Annotated[PerAxis, NumberOrVector3(DAMPING_ROTATION)] = Field(
        description=_d("Rotational damping [Nms/rad].", DAMPING_ROTATION)
    )


def _damping_tag(value: Any) -> str:
    if isinstance(value, DampingRatio | Damping):
        return "ratio" if isinstance(value, DampingRatio) else "explicit"
    return "ratio" if isinstance(value, dict) and "ratio" in value else "explicit"


DampingSpec = Annotated[
    Annotated[DampingRatio, Tag("ratio")] | Annotated[Damping, Tag("explicit")],
    Discriminator(_damping_tag),
]


class ForcePid(StrictModel):
    """The force PID of eqs. 14–15 on the force error f̃ = f_d − f_ext."""

    kp: Annotated[Scalar, Number(FORCE_KP)] | None = Field(
        None, description=_d(f"Proportional gain k_p [-]. Default {DEFAULT_FORCE_KP:g}.", FORCE_KP)
    )
    ki: Annotated[Scalar, Number(FORCE_KI)] | None = Field(
        None, description=_d(f"Integral gain k_i [1/s]. Default {DEFAULT_FORCE_KI:g}.", FORCE_KI)
    )
    kd: Annotated[Scalar, Number(FORCE_KD_S)] | None = Field(
        None,
        description=_d(f"Derivative gain k_d [s]. Default {DEFAULT_FORCE_KD:g}.", FORCE_KD_S),
    )
    integral_limit: Annotated[Scalar, Number(FORCE_N)] | None = Field(
        None,
        description=_d(
            "Anti-windup: bound on |k_i ∫f̃ dt| per axis [N]. "
            f"Default {DEFAULT_FORCE_INTEGRAL_LIMIT:g}.",
            FORCE_N,
        ),
    )


class Gains(StrictModel):
    """Force/impedance controller gains (eqs. 11–16). Omitted values are inherited: a
    primitive's gains override the skill's, which override the defaults."""

    stiffness: Stiffness | None = Field(None, description="Cartesian stiffness K_C of eq. 11.")
    damping: DampingSpec | None = Field(
        None,
        description="Cartesian damping D_C of eq. 11: {ratio: ζ} or {translation, rotation}. "
        f"Default ratio {DEFAULT_DAMPING_RATIO:g}.",
    )
    nullspace_stiffness: Annotated[Scalar, Number(NULLSPACE_STIFFNESS)] | None = Field(
        None,
        description=_d(
            "Stiffness of the null-space posture term [Nm/rad]. "
            f"Default {DEFAULT_NULLSPACE_STIFFNESS:g}.",
            NULLSPACE_STIFFNESS,
        ),
    )
    force_pid: ForcePid | None = Field(None, description="Force PID of eqs. 14–15.")
    delta_frc: Annotated[Scalar, Number(DELTA_FRC_M)] | None = Field(
        None,
        description=_d(
            "δ_frc of the shaping function eq. 16: the deviation along the force axis over "
            f"which force control fades out [m]. Default {DEFAULT_DELTA_FRC:g}.",
            DELTA_FRC_M,
        ),
    )


# --------------------------------------------------------------------------- transitions


class Arrived(StrictModel):
    """The pose reached the DMP goal g (Alg. 1 lines 8 and 13: g = x_r) within tolerances."""

    when: Literal["arrived"] = Field(description="Condition: arrived at the goal pose.")
    position_tolerance: Annotated[Scalar, Number(POSITION_TOLERANCE_M)] = Field(
        0.002,
        description=_d("Distance of the tool tip from the goal [m].", POSITION_TOLERANCE_M),
    )
    orientation_tolerance: Annotated[Scalar, Number(ORIENTATION_TOLERANCE_RAD)] = Field(
        0.05,
        description=_d(
            "Angle between the tool orientation and the goal's [rad].", ORIENTATION_TOLERANCE_RAD
        ),
    )
    then: TargetName = "next"


class Completed(StrictModel):
    """The desired motion and force profile was achieved (Alg. 1 line 11): the DMP ran its
    duration and, if a tolerance is given, the contact force is within it of f_d."""

    when: Literal["completed"] = Field(description="Condition: motion and force profile done.")
    force_tolerance: Annotated[Scalar, Number(FORCE_N)] | None = Field(
        None,
        description=_d("Maximum |f_ext − f_d| along the force direction at the end [N].", FORCE_N),
    )
    then: TargetName = "next"


class ForceAbove(StrictModel):
    """The contact force exceeds a threshold: contact is established."""

    when: Literal["force_above"] = Field(description="Condition: contact force above threshold.")
    threshold: Annotated[Scalar, Number(FORCE_N)] = Field(
        description=_d("Force threshold [N].", FORCE_N)
    )
    axis: Axis | None = Field(
        None,
        description="Task-frame direction along which the force the tool exerts is measured "
        "[-]; none: the magnitude of the force.",
    )
    then: TargetName = "next"


class ContactLost(StrictModel):
    """Contact loss (eq. 20: f_extᵀ x̃ > 0): μ = 0, g ← the last pose in contact, and the
    establish_contact primitive is repeated (Alg. 1 line 10)."""

    when: Literal["contact_lost"] = Field(description="Condition: contact was lost.")
    force_below: Annotated[Scalar, Number(FORCE_N)] = Field(
        1.0,
        description=_d(
            "Contact counts as lost once the contact force stays below this [N].", FORCE_N
        ),
    )
    min_duration: Annotated[Scalar, Number(MIN_DURATION_S)] = Field(
        0.02,
        description=_d("... for at least this long, against sensor noise [s].", MIN_DURATION_S),
    )
    then: str | None = Field(
        None,
        description="The establish_contact primitive to repeat, or 'fail'. Default: the closest "
        "establish_contact before this primitive.",
    )
    resume: Literal["last_contact", "goal"] = Field(
        "last_contact",
        description="Where the repeated establish_contact aims: 'last_contact' (Alg. 1 line 10: "
        "the last pose in contact, 2 mm further along the last contact force) or 'goal' (its "
        "own goal as written: a tool that must re-enter the way it first went in, as a lever's "
        "nose under a lid that fell shut).",
    )


class Timeout(StrictModel):
    """The primitive ran too long."""

    when: Literal["timeout"] = Field(description="Condition: time in the primitive exceeded.")
    after: Annotated[Scalar, Number(TIMEOUT_S)] = Field(
        description=_d("Time since the primitive started [s].", TIMEOUT_S)
    )
    then: TargetName = "fail"


class SuccessReached(StrictModel):
    """The skill's success criterion holds (e.g. the screw is out)."""

    when: Literal["success"] = Field(description="Condition: the success criterion holds.")
    then: TargetName = "next"


Transition = Annotated[
    Arrived | Completed | ForceAbove | ContactLost | Timeout | SuccessReached,
    Field(discriminator="when"),
]

# --------------------------------------------------------------------------- primitives


class _PrimitiveBase(StrictModel):
    id: Identifier = Field(description="Name of the primitive, unique in the skill.")
    description: str = Field("", description="What the primitive does, for the reader.")
    motion: Motion = Field(description="The DMP motion policy x_d (eqs. 3–7).")
    gains: Gains | None = Field(None, description="Overrides of the skill's gains.")
    transitions: list[Transition] | None = Field(
        None,
        description="When the primitive ends and where it goes. Replaces the kind's default "
        "transitions; a timeout (default: 3 × duration + 2 s, then fail) and, for apply_force, "
        "contact_lost (back to establish_contact) are always added when not given.",
    )


class Approach(StrictModel):
    """A guarded approach: the tool meets the workpiece slowly, however fast the motion before.

    Over the last ``distance`` of the motion before its goal (which a P1 aims at or just past
    the surface) the tool moves at no more than ``speed``; before that it brakes towards it.
    The DMP is slowed in time, not reshaped: its path is the same."""

    speed: Annotated[Scalar, Number(SPEED_TRANSLATION)] = Field(
        0.005,
        description=_d(
            "Most tool speed over the last `distance` before the goal [m/s]; the first "
            "contact's peak force grows with it.",
            SPEED_TRANSLATION,
        ),
    )
    distance: Annotated[Scalar, Number(APPROACH_DISTANCE_M)] = Field(
        0.01,
        description=_d(
            "Distance to the goal, along the straight line, within which the speed is held "
            "to `speed` [m]; 0: only the goal itself is approached at `speed`.",
            APPROACH_DISTANCE_M,
        ),
    )


class EstablishContact(_PrimitiveBase):
    """P1: align the tool with the workpiece and make contact. Defaults: ends when arrived."""

    kind: Literal["establish_contact"] = Field(description="P1, establish contact (§4.1).")
    approach: Approach | None = Field(
        default_factory=Approach,
        description="The guarded approach onto the workpiece (default: 5 mm/s over the last "
        "10 mm); null: the motion runs at the DMP's own speed to its goal.",
    )


class ApplyForce(_PrimitiveBase):
    """P2: apply the force/motion profile. Defaults: ends when completed; contact loss repeats
    the preceding establish_contact."""

    kind: Literal["apply_force"] = Field(description="P2, apply force/motion profile (§4.1).")
    force: Force = Field(description="The force profile f_d (eqs. 8–9 or a constant wrench).")


class BreakContact(_PrimitiveBase):
    """P3: break contact smoothly and safely. Defaults: ends when arrived."""

    kind: Literal["break_contact"] = Field(description="P3, break contact (§4.1).")


Primitive = Annotated[EstablishContact | ApplyForce | BreakContact, Field(discriminator="kind")]

# --------------------------------------------------------------------------- skill level


class Tool(StrictModel):
    """The tool mounted at the flange."""

    name: str = Field(description="Name of the tool, for the reader (e.g. 'screwdriver').")
    tip: ToolVector = Field(
        description=_d(
            "Tool-tip position in the flange frame [m] (the TCP the skill controls); each "
            "component",
            TOOL_OFFSET_M,
        )
    )
    tip_orientation: Quat = Field(
        (1.0, 0.0, 0.0, 0.0),
        description="Tool-tip frame orientation in the flange frame, unit quaternion "
        "[w, x, y, z]. Default: aligned with the flange (z along the tool).",
    )
    mass: Annotated[float, Number(MASS_KG, refs=False)] = Field(
        description=_d("Tool mass [kg].", MASS_KG)
    )
    center_of_mass: ToolVector | None = Field(
        None,
        description=_d(
            "Centre of mass in the flange frame [m]. Default: half-way to the tip.", TOOL_OFFSET_M
        ),
    )
    inertia: Inertia | None = Field(
        None,
        description=_d(
            "Principal moments of inertia about the centre of mass, flange axes [kg m²]. "
            "Default: a slender rod of the tool's mass and length.",
            INERTIA_KG_M2,
        ),
    )


class TaskFrame(StrictModel):
    """The frame the skill is written in, attached to the workpiece. Its pose in the world is
    supplied by the backend at run time (as perception would), so one skill serves a flat and
    an inclined workpiece."""

    name: Identifier = Field(description="Name of the frame, as the backend knows it.")
    description: str = Field("", description="Where the origin is and how the axes point.")


def _task_frame_tag(value: Any) -> str:
    return "full" if isinstance(value, dict | TaskFrame) else "name"


TaskFrameSpec = Annotated[
    Annotated[Identifier, Tag("name")] | Annotated[TaskFrame, Tag("full")],
    Discriminator(_task_frame_tag),
]


class Workspace(StrictModel):
    """An axis-aligned box in the task frame that the tool tip must stay inside."""

    min: Corner = Field(description=_d("Lower corner in the task frame [m].", POSITION_M))
    max: Corner = Field(description=_d("Upper corner in the task frame [m].", POSITION_M))


class Limits(StrictModel):
    """Safety limits of the skill; defaults sit inside the Panda's limits."""

    max_contact_force: Annotated[float, Number(FORCE_N, refs=False)] = Field(
        15.0, description=_d("Largest contact force magnitude allowed [N].", FORCE_N)
    )
    max_tool_speed: Annotated[float, Number(SPEED_TRANSLATION, refs=False)] = Field(
        0.25, description=_d("Largest tool-tip speed [m/s].", SPEED_TRANSLATION)
    )
    max_tool_angular_speed: Annotated[float, Number(SPEED_ANGULAR, refs=False)] = Field(
        1.5, description=_d("Largest tool angular speed [rad/s].", SPEED_ANGULAR)
    )
    workspace: Workspace = Field(
        default_factory=lambda: Workspace(min=(-0.3, -0.3, -0.05), max=(0.3, 0.3, 0.4)),
        description="Box in the task frame the tool tip stays in. Default ±0.3 m in x and y, "
        "−0.05 to 0.4 m in z.",
    )
    timeout: Annotated[float, Number(TIMEOUT_S, refs=False)] = Field(
        120.0, description=_d("Time allowed for the whole skill [s].", TIMEOUT_S)
    )
    reflex_force: Annotated[float, Number(REFLEX_FORCE_N, refs=False)] = Field(
        20.0,
        description=_d(
            "Cartesian force reflex threshold the skill sets on the robot [N] "
            "(franka_control's default: 20 N). max_contact_force must sit below it.",
            REFLEX_FORCE_N,
        ),
    )


def _listed(items: list[str]) -> str:
    """'a', 'b' or 'c'."""
    return f"{', '.join(items[:-1])} or {items[-1]}" if len(items) > 1 else items[0]


# the scene catalogue's success metrics and scene names, as Literals: pydantic makes them the
# JSON Schema's enums and names the valid values in its errors. A type checker cannot read a
# Literal built at run time; to it they are str.
if TYPE_CHECKING:
    Metric = str
    SceneName = str
else:
    Metric = Literal[tuple(m.name for m in SUCCESS_METRICS)]
    SceneName = Literal[SCENE_NAMES]


class TruthCheck(StrictModel):
    """The simulation's check of the sensed success criterion: the scene's ground truth (a
    metric the robot cannot measure), reported beside the sensed verdict, never read by the
    skill."""

    metric: Metric = Field(
        description="Task-state quantity of the scene: "
        + _listed([f"'{m.name}' [{m.unit}]" for m in SUCCESS_METRICS])
        + "."
    )
    at_least: Annotated[Scalar, Number(SUCCESS_VALUE)] = Field(
        description=_d(
            "The ground truth says success from this value on [its unit].", SUCCESS_VALUE
        )
    )


class ForceHeld(StrictModel):
    """The measured force, along a task-frame axis or its magnitude, at least ``at_least``
    (and, with a ``tolerance``, within it of ``at_least``) without a break for ``duration``."""

    kind: Literal["force_held"] = Field(description="Criterion: a force held for a time.")
    axis: Axis | None = Field(
        None,
        description="Task-frame direction along which the force the tool exerts is measured "
        "[-]; none: the magnitude of the force.",
    )
    at_least: Annotated[Scalar, Number(FORCE_N)] = Field(
        description=_d("The least force [N].", FORCE_N)
    )
    tolerance: Annotated[Scalar, Number(FORCE_N)] | None = Field(
        None,
        description=_d(
            "The force must also stay within this of `at_least` [N]; none: any force above.",
            FORCE_N,
        ),
    )
    duration: Annotated[Scalar, Number(HOLD_S)] = Field(
        description=_d("Time the force is held without a break [s].", HOLD_S)
    )


class Span(StrictModel):
    """A span along a task-frame axis that a displacement must be reached over, at every
    point (a cut's depth along its whole line), resolved in bins."""

    # `from` is a Python keyword: the field has another name, the file (and a dump) says `from`
    model_config = ConfigDict(**StrictModel.model_config, serialize_by_alias=True)

    axis: Axis = Field(description="Task-frame direction of the span [-] (normalised).")
    start: Annotated[Scalar, Number(POSITION_M)] = Field(
        alias="from",
        description=_d("Where the span begins, the tip's coordinate along `axis` [m].", POSITION_M),
    )
    to: Annotated[Scalar, Number(POSITION_M)] = Field(
        description=_d("Where it ends [m] (beyond `from`).", POSITION_M)
    )
    bin: Annotated[Scalar, Number(BIN_M)] = Field(
        0.001, description=_d("The span's resolution: its bins' length [m].", BIN_M)
    )


class Displacement(StrictModel):
    """The tool tip moved at least ``at_least`` along a task-frame axis (signed) from a
    reference: the screw's rise under the bit, the height a hook lifted a lid to, the depth a
    blade reached (at every point of a line, with ``over``)."""

    # `from` is a Python keyword: the field has another name, the file (and a dump) says `from`
    model_config = ConfigDict(**StrictModel.model_config, serialize_by_alias=True)

    kind: Literal["displacement"] = Field(description="Criterion: a displacement reached.")
    axis: Axis = Field(
        description="Task-frame direction the displacement is counted along [-] (normalised; "
        "signed: [0, 0, -1] counts a descent)."
    )
    at_least: Annotated[Scalar, Number(DISPLACEMENT_M)] = Field(
        description=_d("The least displacement [m].", DISPLACEMENT_M)
    )
    reference: Literal["first_contact", "start", "origin"] = Field(
        "first_contact",
        alias="from",
        description="Where it is counted from: 'first_contact' (the tip where the skill first "
        "made contact, by eq. 9's switch), 'start' (the tip at the skill's start) or 'origin' "
        "(the task frame's origin: the tip's coordinate itself).",
    )
    in_contact: bool = Field(
        False,
        description="Count only the tip's positions while in contact (eq. 9's switch): a tool "
        "lifted off does not count.",
    )
    min_force: Annotated[Scalar, Number(FORCE_N)] | None = Field(
        None,
        description=_d(
            "Count only the tip's positions while the measured contact force is at least this "
            "[N] (the first contact too): a wrench estimate's bias near eq. 9's threshold does "
            "not make the air count as contact; none: no such bound.",
            FORCE_N,
        ),
    )
    over: Span | None = Field(
        None,
        description="Reach it at every point of this span (every bin must see it); none: anywhere.",
    )


class PoseReached(StrictModel):
    """The tool tip reached a task-frame position (and orientation) within tolerances."""

    kind: Literal["pose_reached"] = Field(description="Criterion: a pose reached.")
    position: Position = Field(description=_d("Task-frame tip position [m].", POSITION_M))
    position_tolerance: Annotated[Scalar, Number(POSITION_TOLERANCE_M)] = Field(
        0.002,
        description=_d("Distance of the tool tip from it [m].", POSITION_TOLERANCE_M),
    )
    orientation: Quat | None = Field(
        None,
        description="Task-frame tip orientation, unit quaternion [w, x, y, z]; none: any.",
    )
    orientation_tolerance: Annotated[Scalar, Number(ORIENTATION_TOLERANCE_RAD)] = Field(
        0.05,
        description=_d(
            "Angle between the tool orientation and it [rad].", ORIENTATION_TOLERANCE_RAD
        ),
    )


class FreeTurn(StrictModel):
    """The tool turned at least ``at_least`` about a task-frame axis, in contact, while the
    measured moment about it stayed below ``moment_below`` (a screw out of its thread turns
    free): a moment at or above it starts the count again."""

    kind: Literal["free_turn"] = Field(description="Criterion: a free turn.")
    axis: Axis = Field(
        description="Task-frame axis [-] (normalised; the turn counted positive about it, "
        "right-handed)."
    )
    at_least: Annotated[Scalar, Number(TURN_RAD)] = Field(
        description=_d("The least turn [rad].", TURN_RAD)
    )
    moment_below: Annotated[Scalar, Number(MOMENT_NM)] = Field(
        description=_d("The moment about the axis stays below this [Nm].", MOMENT_NM)
    )


def _no_metric_criterion(value: Any) -> Any:
    """The form before sensed criteria, ``success: {metric:, at_least:}``: refused with how
    to write it now."""
    if isinstance(value, dict) and "metric" in value and "kind" not in value:
        metric = value.get("metric")
        raise PydanticCustomError(
            "success_metric",
            "success is now a criterion the robot senses (kind: force_held, displacement, "
            "pose_reached or free_turn), e.g. `success: {kind: displacement, axis: [0, 0, 1], "
            "at_least: 0.0015, in_contact: true}`; the scene's metric is the simulation's "
            f"check of it: `simulation: {{scene: ..., check: {{metric: {metric}, at_least: "
            "...}}`",
        )
    return value


SuccessCriterion = Annotated[
    ForceHeld | Displacement | PoseReached | FreeTurn,
    Field(discriminator="kind"),
    BeforeValidator(_no_metric_criterion),
]


class Repeat(StrictModel):
    """Repeat a block of primitives until the success criterion holds (e.g. turn strokes)."""

    first: str | None = Field(
        None, description="Id of the block's first primitive. Default: the first."
    )
    last: str | None = Field(
        None, description="Id of the block's last primitive. Default: the last."
    )
    max_count: int = Field(ge=1, le=1000, description="Most executions of the block [-].")
    after_success: int = Field(
        0,
        ge=0,
        le=100,
        description="Executions of the block once the success criterion holds, beyond "
        "max_count's [-]: a margin for what the sensing cannot resolve (the unscrew's rise, "
        "read a tenth of a mm off, stops the block short of the thread's end). Default 0.",
    )


class Simulation(StrictModel):
    """The simulated scene this skill is meant for, used by `tskill run --backend mujoco`."""

    scene: SceneName = Field(
        description="Task scene: " + _listed([f"'{n}'" for n in SCENE_NAMES]) + "."
    )
    settings: dict[ParamName, float] = Field(
        default_factory=dict,
        description="Scene settings, each overridable with `--set scene.NAME=VALUE`; names carry "
        "their unit (e.g. inclination_deg [deg], pitch_mm [mm]).",
    )
    plant: Literal["ideal", "realistic"] | None = Field(
        None,
        description="The robot's imperfections the run simulates by default: "
        + _listed([f"'{n}'" for n in PLANTS])
        + " (`--plant` overrides it; default: 'ideal').",
    )
    check: TruthCheck | None = Field(
        None,
        description="The scene's ground truth that checks the sensed success criterion (the "
        "summary reports both and whether they agree); none: the scene's metrics are only "
        "reported.",
    )


class Skill(StrictModel):
    """A tactile skill: P1–P3 primitives, their parameters θ, limits and success criterion."""

    skill: Identifier = Field(description="Name of the skill.")
    version: Annotated[
        str,
        BeforeValidator(lambda v: str(v) if isinstance(v, int) and not isinstance(v, bool) else v),
        StringConstraints(pattern=r"^\d+(\.\d+){0,2}$"),
        WithJsonSchema(
            {"anyOf": [{"type": "string", "pattern": r"^\d+(\.\d+){0,2}$"}, {"type": "integer"}]}
        ),
    ] = Field(description="Version of this skill file [text: '1', '1.2' or '1.2.0'].")
    description: str = Field("", description="What the skill does, for the reader.")
    robot: Literal["panda"] = Field("panda", description="Robot the skill is written for.")
    tool: Tool = Field(description="The tool at the flange.")
    task_frame: TaskFrameSpec = Field(
        description="The frame attached to the workpiece that goals are written in (a name, or "
        "{name, description})."
    )
    params: dict[ParamName, ParamEntry] = Field(
        default_factory=dict,
        description="θ, the parameter server (Alg. 1 line 2, eq. 19): named numbers or vectors "
        "[in the units of the fields that reference them as $name]; "
        "`--set params.NAME=VALUE` overrides them.",
    )
    gains: Gains = Field(default_factory=Gains, description="Gains for every primitive.")
    primitives: list[Primitive] = Field(
        min_length=1, description="The primitives P1–P3, in the order they run."
    )
    repeat: Repeat | None = Field(None, description="Repetition of a block of primitives.")
    limits: Limits = Field(default_factory=Limits, description="Safety limits.")
    success: SuccessCriterion | None = Field(
        None,
        description="The skill's success criterion, decided from what the robot measures "
        "(tip pose in the task frame, wrench, contact): ends a repeated block and the "
        "`success` transition. Default: none, the skill succeeds when its primitives complete "
        "(its last primitive ends without a `fail`; a repeated block runs its max_count times).",
    )
    simulation: Simulation | None = Field(
        None, description="The simulated scene to run the skill in (ignored on hardware)."
    )
