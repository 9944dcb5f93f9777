"""``free_turn``: the tool turned at least θ [rad] about a task-frame axis, in contact, while
the measured moment about that axis stayed below M [Nm] (a screw out of its thread turns
free; in its thread it resists). The turn is summed from cycle to cycle: the world-frame
rotation from the last cycle's orientation to this one's, q ⊗ q_prev⁻¹, has the twist angle
2 atan2(v·a, w) about the axis a (swing-twist decomposition), positive right-handed about a.
A moment at or above M starts the count again; out of contact nothing counts (a bit turned
back in the air), and the count goes on when contact is back. ``value`` is the largest count
reached [rad]."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from ...compiled import CheckContext, CriterionState, FloatArray
from ..report import Loc
from ..resolve import Resolver
from ..schema import skill as lang
from ..schema.bounds import MOMENT_NM, TURN_RAD
from .base import CompilableCriterion, TaskAxis, compile_axis

__all__ = ["CRITERION", "FreeTurnCriterion", "FreeTurnState", "twist_angle"]


def twist_angle(
    q: tuple[float, float, float, float], p: tuple[float, float, float, float], axis: TaskAxis
) -> float:
    """The angle [rad] of the rotation from ``p`` to ``q`` (world-frame unit quaternions, w, x,
    y, z) about the world axis of ``axis``: q ⊗ p⁻¹'s twist about it, in (−π, π]."""
    qw, qx, qy, qz = q
    pw, px, py, pz = p
    # r = q ⊗ conj(p)
    rw = qw * pw + qx * px + qy * py + qz * pz
    rx = -qw * px + qx * pw - qy * pz + qz * py
    ry = -qw * py + qx * pz + qy * pw - qz * px
    rz = -qw * pz - qx * py + qy * px + qz * pw
    along = axis.a0 * rx + axis.a1 * ry + axis.a2 * rz
    if rw < 0.0:  # the short way round
        rw, along = -rw, -along
    return 2.0 * math.atan2(along, rw)


class FreeTurnState(CriterionState):
    """The axis in the world, the last cycle's orientation (w, x, y, z; NaN: none yet) and the
    turn counted since the count last started [rad]."""

    __slots__ = ("count", "frame", "pw", "px", "py", "pz")

    def __init__(self) -> None:
        super().__init__()
        self.frame = TaskAxis()
        self.pw = self.px = self.py = self.pz = math.nan
        self.count = 0.0


@dataclass(frozen=True, slots=True)
class FreeTurnCriterion(CompilableCriterion):
    kind: ClassVar[str] = "free_turn"
    unit: ClassVar[str] = "rad"

    axis: FloatArray  # (3,) unit, task frame
    at_least: float  # θ [rad]
    moment_below: float  # M [Nm]

    @classmethod
    def compile(cls, spec: lang.FreeTurn, loc: Loc, resolver: Resolver) -> FreeTurnCriterion:
        r = resolver
        return cls(
            compile_axis(r, spec.axis, (*loc, "axis")),
            r.scalar(spec.at_least, (*loc, "at_least"), TURN_RAD),
            r.scalar(spec.moment_below, (*loc, "moment_below"), MOMENT_NM),
        )

    @property
    def target(self) -> float:
        return self.at_least

    def new_state(self) -> FreeTurnState:
        return FreeTurnState()

    def reset(self, state: FreeTurnState, ctx: CheckContext) -> None:
        state.holds, state.value, state.count = False, 0.0, 0.0
        state.frame.set(self.axis, ctx)
        state.pw, state.px, state.py, state.pz = ctx.quat.tolist()

    def update(self, state: FreeTurnState, ctx: CheckContext) -> bool:
        if state.holds:
            return True
        q = ctx.quat
        qw, qx, qy, qz = float(q[0]), float(q[1]), float(q[2]), float(q[3])
        frame = state.frame
        if ctx.in_contact:
            w = ctx.wrench
            moment = frame.a0 * float(w[3]) + frame.a1 * float(w[4]) + frame.a2 * float(w[5])
            if abs(moment) >= self.moment_below:
                state.count = 0.0
            else:
                d = twist_angle((qw, qx, qy, qz), (state.pw, state.px, state.py, state.pz), frame)
                state.count = max(0.0, state.count + d)
                if state.count > state.value:
                    state.value = state.count
                state.holds = state.count >= self.at_least
        state.pw, state.px, state.py, state.pz = qw, qx, qy, qz
        return state.holds

    def describe(self) -> str:
        about = "[" + ", ".join(f"{round(a, 3):g}" for a in self.axis) + "]"
        return (
            f"turned {self.at_least:g} rad about {about} with the moment below "
            f"{self.moment_below:g} Nm"
        )


CRITERION = FreeTurnCriterion
