"""Warnings for values inside their range that a Panda skill is unlikely to mean: each names the
number that makes it so. (Values outside their range are errors of the schema's bounds.)

- a force profile that pulls the tool away from the part: f_d points the way the following
  break_contact leaves the part (from the preceding establish_contact's goal), and not along the
  primitive's own motion (a lever lifting a lid moves the way it pulls);
- gains that ask for more than ``limits.max_contact_force`` at the first millimetre of position
  error (K_C of eq. 11 times 1 mm), so that the first contact already reaches the limit;
- a shaping width δ_frc (eq. 16) under 0.1 mm, which makes ρ_frc a switch that the position's
  noise flips;
- an establish_contact whose timeout may end it before its guarded approach is through: the
  approach can add up to ``distance / speed`` to the DMP's duration λ.
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import CompiledLimits, CompiledPrimitive, FloatArray, PrimitiveKind
from .conditions.timeout import TimeoutCondition
from .report import Loc, Report
from .resolve import format_vector
from .schema import Skill

__all__ = ["FIRST_MILLIMETRE_M", "MIN_PLAUSIBLE_DELTA_FRC_M", "check_plausibility"]

FIRST_MILLIMETRE_M = 1e-3  # the position error a contact starts with [m]
MIN_PLAUSIBLE_DELTA_FRC_M = 1e-4  # below it eq. 16's fade is a switch [m]


def check_plausibility(
    report: Report, model: Skill, primitives: tuple[CompiledPrimitive, ...], limits: CompiledLimits
) -> None:
    for p in primitives:
        _check_force_direction(report, primitives, p)
        if p.kind is not PrimitiveKind.BREAK_CONTACT:
            _check_first_millimetre(report, model, p, limits)
        _check_delta_frc(report, model, p)
        _check_guarded_timeout(report, model, p)


def _goal_position(p: CompiledPrimitive) -> FloatArray | None:
    m = p.motion
    return m.position if m.mode == "goal" and m.position is not None else None


def _check_force_direction(
    report: Report, primitives: tuple[CompiledPrimitive, ...], p: CompiledPrimitive
) -> None:
    if p.kind is not PrimitiveKind.APPLY_FORCE:
        return
    before = [q for q in primitives[: p.index] if q.kind is PrimitiveKind.ESTABLISH_CONTACT]
    after = [q for q in primitives[p.index + 1 :] if q.kind is PrimitiveKind.BREAK_CONTACT]
    if not before or not after:
        return
    p1, p3 = before[-1], after[0]
    contact = _goal_position(p1)
    if contact is None or not np.all(np.isfinite(contact)):
        return
    # the way P3 leaves the part, from where P1 made contact (task frame)
    if p3.motion.mode == "offset" and p3.motion.frame == "task" and p3.motion.position is not None:
        away = p3.motion.position
    elif (g3 := _goal_position(p3)) is not None:
        away = g3 - contact
    else:
        return
    # the primitive's own motion, and its desired force there (task frame)
    own = _goal_position(p)
    if own is not None:
        move = own - contact
    elif p.motion.mode == "offset" and p.motion.frame == "task" and p.motion.position is not None:
        move = p.motion.position
    else:
        move = np.zeros(3)
    f = p.force
    if f.mode == "wrench" and f.frame == "task":
        force = f.wrench[:3]
    elif f.mode == "stiffness":
        # x_zf from the task frame's origin, or from the contact (the primitive's start)
        origin = contact if f.zero_force_from == "first_contact" else np.zeros(3)
        at = own if own is not None else contact
        force = f.stiffness * (origin + f.zero_force_position - at)
        magnitude = float(np.linalg.norm(force))
        if magnitude > f.max_force:  # eq. 8 bounded by max_force, its direction kept
            force = force * (f.max_force / magnitude)
    else:
        return
    if not (np.all(np.isfinite(force)) and np.all(np.isfinite(away))):
        return
    n_force, n_away = float(np.linalg.norm(force)), float(np.linalg.norm(away))
    if n_force == 0.0 or n_away == 0.0:
        return
    if float(force @ away) > 0.0 and float(force @ move) <= 0.0:
        loc: Loc = ("primitives", p.index, "force")
        report.warn(
            (*loc, "wrench" if f.mode == "wrench" else "stiffness"),
            f"the desired force {format_vector(np.round(force, 6))} N points the way "
            f"'{p3.id}' leaves the part ({format_vector(np.round(away, 6))} m from where "
            f"'{p1.id}' makes contact), not along this primitive's motion: the tool would pull "
            "away from the workpiece (pressing into it takes the opposite sign)",
        )


def _gains_loc(model: Skill, p: CompiledPrimitive, *field: str) -> Loc:
    """Where ``gains.FIELD...`` that ``p`` runs with is written: in its own gains, or the
    skill's (the compiler's layering of gains)."""
    node: object = model.primitives[p.index].gains
    for name in field:
        node = getattr(node, name, None)
    own: Loc = ("primitives", p.index, "gains")
    return (*(own if node is not None else ("gains",)), *field)


def _check_first_millimetre(
    report: Report, model: Skill, p: CompiledPrimitive, limits: CompiledLimits
) -> None:
    k = float(np.max(p.gains.stiffness[:3]))
    force = k * FIRST_MILLIMETRE_M
    if force > limits.max_contact_force:
        report.warn(
            _gains_loc(model, p, "stiffness", "translation"),
            f"a translational stiffness of {k:g} N/m asks for {force:.3g} N at "
            f"{FIRST_MILLIMETRE_M * 1e3:g} mm of position error, more than "
            f"limits.max_contact_force ({limits.max_contact_force:g} N): the first millimetre "
            "of contact already reaches the limit",
        )


def _check_delta_frc(report: Report, model: Skill, p: CompiledPrimitive) -> None:
    d = p.gains.delta_frc
    if p.kind is not PrimitiveKind.APPLY_FORCE or not d < MIN_PLAUSIBLE_DELTA_FRC_M:
        return
    report.warn(
        _gains_loc(model, p, "delta_frc"),
        f"δ_frc = {d:g} m: force control would fade out within "
        f"{MIN_PLAUSIBLE_DELTA_FRC_M * 1e3:g} mm of deviation, a switch that the position's "
        "noise flips (eq. 16)",
    )


def _check_guarded_timeout(report: Report, model: Skill, p: CompiledPrimitive) -> None:
    a = p.approach
    if a is None or a.speed <= 0.0:
        return
    longest = p.motion.duration + a.distance / a.speed
    if not math.isfinite(longest):  # a value already reported as an error
        return
    for tr in p.transitions:
        c = tr.condition
        if not isinstance(c, TimeoutCondition) or c.after >= longest:
            continue
        written = model.primitives[p.index].transitions or []
        j = next((k for k, t in enumerate(written) if t.when == "timeout"), None)
        loc: Loc = ("primitives", p.index)
        report.warn(
            loc if tr.implicit or j is None else (*loc, "transitions", j, "after"),
            f"the timeout after {c.after:g} s may end '{p.id}' before its guarded approach is "
            f"through: λ = {p.motion.duration:g} s plus up to {a.distance * 1e3:g} mm at "
            f"{a.speed * 1e3:g} mm/s is {longest:g} s",
        )
