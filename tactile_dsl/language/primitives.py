"""A primitive's motion, force and gains, and the skill's tool and limits: the schema's models
resolved against θ into the compiled policy, with the checks of their meaning (eqs. 3–16)."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from ..compiled import (
    ApproachGuard,
    CompiledLimits,
    ControllerGains,
    DmpParams,
    FloatArray,
    ForceProfile,
    MotionPolicy,
    ToolModel,
    frozen_array,
)
from ..panda_limits import CARTESIAN_REFLEX_TORQUE_NM, CONTROL_PERIOD_S
from .report import Loc
from .resolve import Resolver, format_vector
from .schema import Skill
from .schema import skill as lang
from .schema.bounds import (
    APPROACH_DISTANCE_M,
    DAMPING_RATIO,
    DAMPING_ROTATION,
    DAMPING_TRANSLATION,
    DELTA_FRC_M,
    DURATION_S,
    FORCE_KD_S,
    FORCE_KI,
    FORCE_KP,
    FORCE_N,
    NULLSPACE_STIFFNESS,
    POSITION_M,
    SPEED_TRANSLATION,
    STIFFNESS_OMEGA,
    STIFFNESS_ROTATION,
    STIFFNESS_TRANSLATION,
    WRENCH_COMPONENT,
)

__all__ = [
    "MIN_JERK_PEAK_SPEED_FACTOR",
    "compile_approach",
    "compile_force",
    "compile_gains",
    "compile_limits",
    "compile_motion",
    "compile_tool",
]

_PID_BOUNDS = {"kp": FORCE_KP, "ki": FORCE_KI, "kd": FORCE_KD_S, "integral_limit": FORCE_N}
MIN_JERK_PEAK_SPEED_FACTOR = 1.875  # peak speed of a minimum-jerk profile = 1.875 d / T
_TOOL_ROD_RADIUS = 0.015  # [m], for the default tool inertia


def compile_limits(r: Resolver, model: Skill) -> CompiledLimits:
    """The skill's limits; the contact-force limit below the robot's reflex threshold, the
    workspace a box."""
    lim = model.limits
    if lim.max_contact_force >= lim.reflex_force:
        r.error(
            ("limits", "max_contact_force"),
            f"{lim.max_contact_force:g} N must sit below limits.reflex_force "
            f"({lim.reflex_force:g} N), or the robot's reflex stops the skill first",
        )
    lo, hi = np.array(lim.workspace.min), np.array(lim.workspace.max)
    if np.any(lo >= hi):
        r.error(("limits", "workspace"), "workspace.min must be below workspace.max on every axis")
    return CompiledLimits(
        max_contact_force=lim.max_contact_force,
        max_tool_speed=lim.max_tool_speed,
        max_tool_angular_speed=lim.max_tool_angular_speed,
        workspace_min=frozen_array(lo),
        workspace_max=frozen_array(hi),
        timeout=lim.timeout,
        reflex_force=lim.reflex_force,
    )


def compile_tool(r: Resolver, model: Skill) -> ToolModel:
    """The tool at the flange; without an inertia, a rod of the tool's mass from the flange
    to the tip."""
    t = model.tool
    tip = np.array(t.tip)
    length = float(np.linalg.norm(tip))
    if length > 0.5:
        r.warn(
            ("tool", "tip"),
            f"the tool tip is {length:.2f} m from the flange; is that in metres?",
        )
    com = np.array(t.center_of_mass) if t.center_of_mass is not None else 0.5 * tip
    if t.inertia is not None:
        inertia = np.array(t.inertia)
    else:
        i_perp = t.mass * length**2 / 12.0
        i_axial = 0.5 * t.mass * _TOOL_ROD_RADIUS**2
        inertia = np.maximum([i_perp, i_perp, i_axial], 1e-6)
    return ToolModel(
        name=t.name,
        tip_position=frozen_array(tip),
        tip_orientation=frozen_array(r.orientation(t.tip_orientation, ("tool", "tip_orientation"))),
        mass=t.mass,
        center_of_mass=frozen_array(com),
        inertia=frozen_array(inertia),
    )


def compile_motion(
    r: Resolver, m: lang.GoalMotion | lang.OffsetMotion, loc: Loc, limits: CompiledLimits
) -> MotionPolicy:
    """The DMP of a primitive (eqs. 3–7): its goal inside the workspace, the peak speeds of a
    minimum-jerk offset inside the limits."""
    duration = r.scalar(m.duration, (*loc, "duration"), DURATION_S)
    d = m.dmp
    dmp = DmpParams(
        n_basis=d.basis_functions,
        alpha_z=d.alpha_z,
        beta_z=d.beta_z if d.beta_z is not None else d.alpha_z / 4.0,
        alpha_s=d.alpha_s,
        integration=d.integration,
        weights_position=_weights(r, d, "position", (*loc, "dmp", "weights", "position")),
        weights_orientation=_weights(r, d, "orientation", (*loc, "dmp", "weights", "orientation")),
        scale_position=_scales(r, d, "position_scale", (*loc, "dmp", "weights", "position_scale")),
        scale_orientation=_scales(
            r, d, "orientation_scale", (*loc, "dmp", "weights", "orientation_scale")
        ),
    )
    _check_integration(r, dmp, duration, loc)
    position: FloatArray | None = None
    orientation: FloatArray | None = None
    rotation: FloatArray | None = None
    frame: Literal["task", "tool"] = "task"
    if isinstance(m, lang.GoalMotion):
        mode: Literal["goal", "offset"] = "goal"
        g = m.goal
        if g.position is None and g.orientation is None:
            r.error((*loc, "goal"), "a goal needs a position, an orientation or both")
        if g.position is not None:
            position = r.vector(g.position, 3, (*loc, "goal", "position"), POSITION_M)
            if np.all(np.isfinite(position)) and (
                np.any(position < limits.workspace_min) or np.any(position > limits.workspace_max)
            ):
                r.error(
                    (*loc, "goal", "position"),
                    f"goal {format_vector(position)} m lies outside limits.workspace "
                    f"[{format_vector(limits.workspace_min)}, "
                    f"{format_vector(limits.workspace_max)}]",
                )
        if g.orientation is not None:
            orientation = r.orientation(g.orientation, (*loc, "goal", "orientation"))
    else:
        mode = "offset"
        o = m.offset
        frame = o.frame
        position = r.vector(o.translation, 3, (*loc, "offset", "translation"), POSITION_M)
        if o.rotation is not None:
            rotation = r.rotation_vector(o.rotation, (*loc, "offset", "rotation"))
            angle = float(np.linalg.norm(rotation))
            if dmp.weights_orientation is not None and angle > math.pi:
                r.error(
                    (*loc, "offset", "rotation"),
                    f"a rotation of {angle:.3g} rad (more than π) with learned "
                    "orientation weights is not supported; split it into two primitives",
                )
        if duration > 0 and dmp.weights_position is None:
            speed = MIN_JERK_PEAK_SPEED_FACTOR * float(np.linalg.norm(position)) / duration
            if speed > limits.max_tool_speed:
                r.error(
                    (*loc, "duration"),
                    f"the motion's peak speed would be {speed:.3g} m/s, above "
                    f"limits.max_tool_speed ({limits.max_tool_speed:g} m/s); "
                    "lengthen the duration",
                )
        if rotation is not None and duration > 0 and dmp.weights_orientation is None:
            speed = MIN_JERK_PEAK_SPEED_FACTOR * float(np.linalg.norm(rotation)) / duration
            if speed > limits.max_tool_angular_speed:
                r.error(
                    (*loc, "duration"),
                    f"the motion's peak angular speed would be {speed:.3g} rad/s, above "
                    f"limits.max_tool_angular_speed ({limits.max_tool_angular_speed:g} "
                    "rad/s); lengthen the duration",
                )
    return MotionPolicy(
        mode=mode,
        duration=duration,
        position=None if position is None else frozen_array(position),
        orientation=None if orientation is None else frozen_array(orientation),
        rotation=None if rotation is None else frozen_array(rotation),
        frame=frame,
        dmp=dmp,
    )


def _check_integration(r: Resolver, dmp: DmpParams, duration: float, loc: Loc) -> None:
    """The DMP's integration at the control period T is stable: eqs. 3–5 are linear in (y, z)
    and s, with poles μ = (−α_z ± √(α_z² − 4 α_z β_z)) / (2λ) and −α_s/λ; an Euler step
    multiplies by 1 + μT, an RK4 step by 1 + μT + (μT)²/2 + (μT)³/6 + (μT)⁴/24, and either
    must stay within 1 in magnitude, or the tables grow without bound."""
    if not duration > 0:
        return
    a, b = dmp.alpha_z, dmp.beta_z
    disc = complex(a * a - 4.0 * a * b) ** 0.5
    poles = (
        (-a + disc) / (2.0 * duration),
        (-a - disc) / (2.0 * duration),
        -dmp.alpha_s / duration,
    )
    growth = 0.0
    for mu in poles:
        z = mu * CONTROL_PERIOD_S
        step = 1 + z if dmp.integration == "euler" else 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
        growth = max(growth, abs(step))
    if growth > 1.0:
        r.error(
            (*loc, "dmp"),
            f"the DMP's {dmp.integration} integration at {CONTROL_PERIOD_S * 1e3:g} ms diverges "
            f"for alpha_z = {a:g}, beta_z = {b:g}, alpha_s = {dmp.alpha_s:g} over a duration of "
            f"{duration:g} s (each step multiplies by {growth:.3g}; eqs. 3–5): lower the "
            "constants or lengthen the duration",
        )


def _scales(r: Resolver, d: lang.DmpSettings, which: str, loc: Loc) -> FloatArray | None:
    values = None if d.weights is None else getattr(d.weights, which)
    if values is None:
        return None
    if len(values) != 3:
        r.error(loc, f"expected 3 entries (a number or null per axis), got {len(values)}")
        return None
    if any(v is not None and not v > 0 for v in values):
        r.error(loc, "a fixed scale must be a positive number (or null for eq. 6)")
        return None
    return frozen_array([math.nan if v is None else v for v in values])


def _weights(r: Resolver, d: lang.DmpSettings, which: str, loc: Loc) -> FloatArray | None:
    rows = None if d.weights is None else getattr(d.weights, which)
    if rows is None:
        return None
    n = d.basis_functions
    if len(rows) != 3 or any(len(row) != n for row in rows):
        shape = f"{len(rows)} rows of {sorted({len(row) for row in rows})}"
        r.error(loc, f"expected 3 rows of {n} weights (dmp.basis_functions), got {shape}")
        return None
    w = np.array(rows, dtype=float)
    if not np.all(np.isfinite(w)):
        r.error(loc, "weights must be finite numbers")
        return None
    return frozen_array(w)


def compile_approach(r: Resolver, p: lang.Primitive, loc: Loc) -> ApproachGuard | None:
    """A P1's guarded approach (None: P2, P3, or a P1 written with ``approach: null``)."""
    if not isinstance(p, lang.EstablishContact) or p.approach is None:
        return None
    a = p.approach
    return ApproachGuard(
        r.scalar(a.speed, (*loc, "speed"), SPEED_TRANSLATION),
        r.scalar(a.distance, (*loc, "distance"), APPROACH_DISTANCE_M),
    )


def compile_force(
    r: Resolver, p: lang.Primitive, loc: Loc, motion: MotionPolicy, limits: CompiledLimits
) -> ForceProfile:
    """f_d of a primitive (eqs. 8–9 or a constant wrench): below the skill's contact-force
    limit and the Panda's torque reflex; 'none' for P1 and P3."""
    zeros6, zeros3 = frozen_array(np.zeros(6)), frozen_array(np.zeros(3))
    if not isinstance(p, lang.ApplyForce):
        return ForceProfile("none", zeros6, "task", zeros3, zeros3)
    f = p.force
    if isinstance(f, lang.WrenchForce):
        w = r.vector(f.wrench, 6, (*loc, "wrench"), WRENCH_COMPONENT)
        magnitude = float(np.linalg.norm(w[:3]))
        if magnitude >= limits.max_contact_force:
            r.error(
                (*loc, "wrench"),
                f"the desired force {magnitude:.3g} N must be below "
                f"limits.max_contact_force ({limits.max_contact_force:g} N)",
            )
        torque = float(np.linalg.norm(w[3:]))
        if torque >= CARTESIAN_REFLEX_TORQUE_NM:
            r.error(
                (*loc, "wrench"),
                f"the desired torque {torque:.3g} Nm is not below the Panda's Cartesian "
                f"torque reflex threshold ({CARTESIAN_REFLEX_TORQUE_NM:g} Nm)",
            )
        if np.all(w == 0):
            r.warn((*loc, "wrench"), "the desired wrench is zero: this primitive applies no force")
        return ForceProfile("wrench", frozen_array(w), f.frame, zeros3, zeros3)
    omega = r.vector(f.stiffness, 3, (*loc, "stiffness"), STIFFNESS_OMEGA)
    x_zf = r.vector(f.zero_force_position, 3, (*loc, "zero_force_position"), POSITION_M)
    max_force = (
        math.inf if f.max_force is None else r.scalar(f.max_force, (*loc, "max_force"), FORCE_N)
    )
    if f.max_force is not None and max_force >= limits.max_contact_force:
        r.error(
            (*loc, "max_force"),
            f"max_force {max_force:.3g} N must be below "
            f"limits.max_contact_force ({limits.max_contact_force:g} N)",
        )
    if motion.mode == "goal" and motion.position is not None and f.zero_force_from == "task":
        # (measured from the first contact, x_zf is known only once the contact is made)
        at_goal = min(float(np.linalg.norm(omega * (x_zf - motion.position))), max_force)
        if at_goal >= limits.max_contact_force:
            r.error(
                (*loc, "stiffness"),
                f"at the goal the model asks for {at_goal:.3g} N (eq. 8), not below "
                f"limits.max_contact_force ({limits.max_contact_force:g} N)",
            )
    return ForceProfile(
        "stiffness",
        zeros6,
        "task",
        frozen_array(omega),
        frozen_array(x_zf),
        max_force,
        f.zero_force_from,
    )


def compile_gains(r: Resolver, model: Skill, own: lang.Gains | None, loc: Loc) -> ControllerGains:
    """Defaults <- the skill's gains <- the primitive's gains, field by field."""
    layers: list[tuple[lang.Gains, Loc]] = [(model.gains, ("gains",))]
    if own is not None:
        layers.append((own, loc))
    k_t = np.full(3, lang.DEFAULT_TRANSLATIONAL_STIFFNESS)
    k_r = np.full(3, lang.DEFAULT_ROTATIONAL_STIFFNESS)
    ratio: float | None = lang.DEFAULT_DAMPING_RATIO
    damping: FloatArray | None = None
    values = {
        "nullspace_stiffness": lang.DEFAULT_NULLSPACE_STIFFNESS,
        "kp": lang.DEFAULT_FORCE_KP,
        "ki": lang.DEFAULT_FORCE_KI,
        "kd": lang.DEFAULT_FORCE_KD,
        "integral_limit": lang.DEFAULT_FORCE_INTEGRAL_LIMIT,
        "delta_frc": lang.DEFAULT_DELTA_FRC,
    }
    for g, gl in layers:
        if g.stiffness is not None:
            if g.stiffness.translation is not None:
                k_t = r.scalar_or_vec3(
                    g.stiffness.translation,
                    (*gl, "stiffness", "translation"),
                    STIFFNESS_TRANSLATION,
                )
            if g.stiffness.rotation is not None:
                k_r = r.scalar_or_vec3(
                    g.stiffness.rotation, (*gl, "stiffness", "rotation"), STIFFNESS_ROTATION
                )
        if isinstance(g.damping, lang.DampingRatio):
            ratio, damping = (
                r.scalar(g.damping.ratio, (*gl, "damping", "ratio"), DAMPING_RATIO),
                None,
            )
        elif isinstance(g.damping, lang.Damping):
            ratio = None
            damping = np.concatenate(
                (
                    r.scalar_or_vec3(
                        g.damping.translation, (*gl, "damping", "translation"), DAMPING_TRANSLATION
                    ),
                    r.scalar_or_vec3(
                        g.damping.rotation, (*gl, "damping", "rotation"), DAMPING_ROTATION
                    ),
                )
            )
        if g.nullspace_stiffness is not None:
            values["nullspace_stiffness"] = r.scalar(
                g.nullspace_stiffness, (*gl, "nullspace_stiffness"), NULLSPACE_STIFFNESS
            )
        if g.delta_frc is not None:
            values["delta_frc"] = r.scalar(g.delta_frc, (*gl, "delta_frc"), DELTA_FRC_M)
        if g.force_pid is not None:
            for name, bound in _PID_BOUNDS.items():
                v = getattr(g.force_pid, name)
                if v is not None:
                    values[name] = r.scalar(v, (*gl, "force_pid", name), bound)
    for stiff, limit, unit, name in (
        (k_t, 5000.0, "N/m", "translation"),
        (k_r, 300.0, "Nm/rad", "rotation"),
    ):
        if np.any(stiff > limit):
            r.warn(
                (*layers[-1][1], "stiffness", name),
                f"a stiffness above {limit:g} {unit} is unusually stiff for a Panda in "
                "contact: expect large forces from small position errors",
            )
    return ControllerGains(
        stiffness=frozen_array(np.concatenate((k_t, k_r))),
        damping_ratio=ratio,
        damping=None if damping is None else frozen_array(damping),
        nullspace_stiffness=values["nullspace_stiffness"],
        kp=values["kp"],
        ki=values["ki"],
        kd=values["kd"],
        integral_limit=values["integral_limit"],
        delta_frc=values["delta_frc"],
    )
