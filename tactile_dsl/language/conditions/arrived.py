"""``arrived``: the pose reached the DMP goal g within tolerances (Alg. 1 lines 8 and 13:
g = x_r)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from ...compiled import CheckContext, PrimitiveKind
from ...geometry import quat_angle
from ..report import Loc
from ..schema import skill as lang
from ..schema.bounds import ORIENTATION_TOLERANCE_RAD, POSITION_TOLERANCE_M
from .base import CompilableCondition, ConditionEnv

__all__ = ["CONDITION", "ArrivedCondition"]


@dataclass(frozen=True, slots=True)
class ArrivedCondition(CompilableCondition):
    when: ClassVar[str] = "arrived"
    kinds: ClassVar[frozenset[PrimitiveKind]] = frozenset(PrimitiveKind)

    position_tolerance: float  # [m]
    orientation_tolerance: float  # [rad]

    @classmethod
    def compile(cls, spec: lang.Arrived, loc: Loc, env: ConditionEnv) -> ArrivedCondition:
        r = env.resolver
        return cls(
            r.scalar(spec.position_tolerance, (*loc, "position_tolerance"), POSITION_TOLERANCE_M),
            r.scalar(
                spec.orientation_tolerance,
                (*loc, "orientation_tolerance"),
                ORIENTATION_TOLERANCE_RAD,
            ),
        )

    def holds(self, ctx: CheckContext, state: Any) -> bool:
        x0, x1, x2 = ctx.x.tolist()
        g0, g1, g2 = ctx.goal_position.tolist()
        d0, d1, d2 = x0 - g0, x1 - g1, x2 - g2
        if d0 * d0 + d1 * d1 + d2 * d2 > self.position_tolerance**2:
            return False
        return quat_angle(ctx.quat, ctx.goal_quaternion) <= self.orientation_tolerance

    def describe(self) -> str:
        mm = f"{self.position_tolerance * 1000:g}"
        return f"arrived within {mm} mm, {self.orientation_tolerance:g} rad"


CONDITION = ArrivedCondition
