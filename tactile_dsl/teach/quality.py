"""The checks a taught primitive must pass before its skill is written, and the rollouts they
(and the tests) judge it by.

A fit is refused (:class:`BadFitError`, exit 1, nothing written) when

- its position reproduction is off by more than :data:`MAX_RMSE_M` RMS (orientation
  :data:`MAX_RMSE_RAD`), on any of its segments;
- a weight exceeds :data:`MAX_WEIGHT` (a forcing term that large is fitting noise or a motion
  that did not end at rest: its rollout swings after λ or when the goal moves);
- its rollout from any of its segments' starts (λ and the settle after it) leaves the skill's
  workspace (the demonstrations' box and its margin).

:func:`goal_shifts` rolls a primitive out with its goal moved by :data:`GOAL_SHIFT_M` along each
task axis and turned by :data:`GOAL_TURN_RAD` about each: the tests hold every taught primitive
to staying smooth there and holding its goal after λ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..compiled import FloatArray
from ..errors import TskillError
from ..geometry import quat_conj, quat_exp, quat_log, quat_mul
from ..motion.basis import DmpConstants
from ..motion.position_dmp import PositionDmp
from ..motion.quaternion_dmp import QuaternionDmp
from .fit import PrimitiveFit
from .outcome import WORKSPACE_MARGIN_M
from .plan import GroupPlan
from .structure import Taught

__all__ = [
    "GOAL_SHIFT_M",
    "GOAL_TURN_RAD",
    "MAX_RMSE_M",
    "MAX_RMSE_RAD",
    "MAX_WEIGHT",
    "SETTLE",
    "BadFitError",
    "Rollout",
    "check_fits",
    "goal_shifts",
    "rollout",
]

MAX_RMSE_M = 1e-3
MAX_RMSE_RAD = math.radians(2.0)
MAX_WEIGHT = 1e4
GOAL_SHIFT_M = 0.005
GOAL_TURN_RAD = math.radians(10.0)
SETTLE = 0.5  # the rollouts run on for this share of λ after it


class BadFitError(TskillError):
    """A taught primitive whose fit is not good enough to run."""


@dataclass(frozen=True)
class Rollout:
    """A primitive's rollout, every 1 ms for λ (1 + SETTLE): position (T, 3) [m], its
    acceleration (T, 3) [m/s²], orientation (T, 4), angular acceleration (T, 3) [rad/s²], and
    the row of λ."""

    position: FloatArray
    acceleration: FloatArray
    quaternion: FloatArray
    angular_acceleration: FloatArray
    at_lambda: int

    def hold_m(self, goal: FloatArray) -> float:
        """The largest distance from ``goal`` after λ [m]."""
        return float(np.max(np.linalg.norm(self.position[self.at_lambda :] - goal, axis=1)))

    def hold_rad(self, goal: FloatArray) -> float:
        """The largest angle from ``goal`` after λ [rad]."""
        rel = quat_mul(self.quaternion[self.at_lambda :], quat_conj(goal)[None, :])
        return float(np.max(2.0 * np.linalg.norm(quat_log(rel), axis=1)))

    @property
    def peak_acceleration(self) -> float:
        """[m/s²]"""
        return float(np.max(np.linalg.norm(self.acceleration, axis=1)))

    @property
    def peak_angular_acceleration(self) -> float:
        """[rad/s²]"""
        return float(np.max(np.linalg.norm(self.angular_acceleration, axis=1)))


def rollout(
    fit: PrimitiveFit, x0: FloatArray, q0: FloatArray, goal_x: FloatArray, goal_q: FloatArray
) -> Rollout:
    """``fit``'s motion from (x0, q0) to (goal_x, goal_q), as the controller integrates it."""
    k = DmpConstants(n_basis=fit.n_basis)
    pos = PositionDmp(fit.weights_position, fit.duration, k, fit.scale_position)
    rot = QuaternionDmp(fit.weights_orientation, fit.duration, k, fit.scale_orientation)
    rx = pos.rollout(x0, goal_x, settle=SETTLE)
    rq = rot.rollout(q0, goal_q, settle=SETTLE)
    n = min(len(rx.x), len(rq.x))
    return Rollout(
        rx.x[:n], rx.xdd[:n], rq.x[:n], rq.xdd[:n], min(round(fit.duration / rx.dt), n - 1)
    )


SMOOTH_FACTOR = 1.5


def rotate_goal(q: FloatArray, axis: FloatArray, angle: float) -> FloatArray:
    """``q`` turned by ``angle`` [rad] about the task axis ``axis`` (unit): a goal turned."""
    out: FloatArray = quat_mul(quat_exp(0.5 * angle * np.asarray(axis, float)), q)
    return out


@dataclass(frozen=True)
class GoalShift:
    """One moved goal's rollout, judged. ``excess``: how much more the peak (angular)
    acceleration is than the unmoved goal's as eq. (6) scales it (its forcing term scaled by
    the new g − x0 over the old, on each axis it scales; the largest ratio), as a share of
    SMOOTH_FACTOR times what the transformation system alone adds for the move,
    α_z β_z |Δg| / λ² (≤ 1: smooth, the shape is not blown up)."""

    label: str
    excess: float
    hold_m: float  # the largest distance from the moved goal after λ [m]
    hold_rad: float  # ... and angle [rad]


def _eq6_ratio(scale: FloatArray, span: FloatArray, moved: FloatArray) -> float:
    """The largest |moved| / |span| over the axes eq. (6) scales (NaN in ``scale``), at least
    1: how much a moved goal scales the forcing term's shape."""
    ratios = [
        abs(float(m)) / abs(float(s))
        for c, s, m in zip(scale, span, moved, strict=True)
        if math.isnan(float(c)) and abs(float(s)) > 0.0
    ]
    return max([1.0, *ratios])


def _rotation_span(q0: FloatArray, g: FloatArray) -> FloatArray:
    out: FloatArray = 2.0 * quat_log(quat_mul(g, quat_conj(q0)))
    return out


def goal_shifts(fit: PrimitiveFit) -> tuple[Rollout, list[GoalShift]]:
    """The rollout from the first segment's start to the goal, and the rollouts to the goal
    moved by ±GOAL_SHIFT_M along each task axis and turned by ±GOAL_TURN_RAD about each."""
    p = fit.pieces[0]
    x0, q0 = p.position[0], p.quaternion[0]
    base = rollout(fit, x0, q0, fit.goal_position, fit.goal_quaternion)
    k = DmpConstants(n_basis=fit.n_basis)
    spring = k.alpha_z * k.beta_z / fit.duration**2
    span_x = fit.goal_position - x0
    span_r = _rotation_span(q0, fit.goal_quaternion)
    out = []
    for j in range(3):
        axis = np.zeros(3)
        axis[j] = 1.0
        for sign in (1.0, -1.0):
            g = fit.goal_position + sign * GOAL_SHIFT_M * axis
            r = rollout(fit, x0, q0, g, fit.goal_quaternion)
            scaled = base.peak_acceleration * _eq6_ratio(fit.scale_position, span_x, g - x0)
            excess = (r.peak_acceleration - scaled) / (SMOOTH_FACTOR * spring * GOAL_SHIFT_M)
            out.append(
                GoalShift(
                    f"goal {sign * GOAL_SHIFT_M * 1e3:+g} mm along {'xyz'[j]}",
                    excess,
                    r.hold_m(g),
                    r.hold_rad(fit.goal_quaternion),
                )
            )
            q = rotate_goal(fit.goal_quaternion, axis, sign * GOAL_TURN_RAD)
            r = rollout(fit, x0, q0, fit.goal_position, q)
            ratio = _eq6_ratio(fit.scale_orientation, span_r, _rotation_span(q0, q))
            scaled = base.peak_angular_acceleration * ratio
            excess = (r.peak_angular_acceleration - scaled) / (
                SMOOTH_FACTOR * spring * GOAL_TURN_RAD
            )
            out.append(
                GoalShift(
                    f"goal turned {math.degrees(sign * GOAL_TURN_RAD):+g}° about {'xyz'[j]}",
                    excess,
                    r.hold_m(fit.goal_position),
                    r.hold_rad(q),
                )
            )
    return base, out


def _box(taught: list[Taught], limits: dict[str, Any] | None) -> tuple[FloatArray, FloatArray]:
    if limits is not None:
        ws = limits["workspace"]
        return np.asarray(ws["min"], float), np.asarray(ws["max"], float)
    pts = np.vstack([t.smoothed.position for t in taught])
    return pts.min(axis=0) - WORKSPACE_MARGIN_M, pts.max(axis=0) + WORKSPACE_MARGIN_M


def check_fits(
    plans: list[GroupPlan], taught: list[Taught], limits: dict[str, Any] | None, smooth_s: float
) -> None:
    """Raise :class:`BadFitError` naming every bad fit and what to try (see the module
    docstring)."""
    lo, hi = _box(taught, limits)
    problems = []
    for plan in plans:
        for fit in plan.fits:
            what = []
            if fit.rmse_position_m > MAX_RMSE_M:
                what.append(
                    f"position RMSE {fit.rmse_position_m * 1e3:.2f} mm (at most "
                    f"{MAX_RMSE_M * 1e3:g} mm)"
                )
            if fit.rmse_orientation_rad > MAX_RMSE_RAD:
                what.append(
                    f"orientation RMSE {math.degrees(fit.rmse_orientation_rad):.2f}° (at most "
                    f"{math.degrees(MAX_RMSE_RAD):g}°)"
                )
            if fit.max_weight > MAX_WEIGHT:
                what.append(f"a weight of {fit.max_weight:.3g} (at most {MAX_WEIGHT:g})")
            for p in fit.pieces:
                r = rollout(fit, p.position[0], p.quaternion[0], p.position[-1], p.quaternion[-1])
                out = (r.position < lo) | (r.position > hi)
                if out.any():
                    row = int(np.argmax(out.any(axis=1)))
                    what.append(
                        f"its rollout from t = {p.start_s:.3f} s leaves the workspace at "
                        f"{np.round(r.position[row] * 1e3, 1).tolist()} mm ({row * 1e-3:.3f} s in)"
                    )
                    break
            if what:
                where = fit.pieces[0]
                problems.append(
                    f"{where.source}: {fit.id} ({fit.kind}, from t = {where.start_s:.3f} s): "
                    + "; ".join(what)
                )
    if problems:
        noise = max(t.smoothed.position_noise_m for t in taught)
        raise BadFitError(
            "the demonstration does not teach a skill that can run; nothing was written:\n"
            + "\n".join(f"  {p}" for p in problems)
            + f"\nThe position noise is about {noise * 1e3:.2f} mm RMS, smoothed over "
            f"{smooth_s:g} s: try a longer smoothing window (--smooth {min(2.0, 3 * smooth_s):g}), "
            "or a longer, slower demonstration."
        )
