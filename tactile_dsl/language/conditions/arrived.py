"""``arrived``: the pose reached the DMP goal g within tolerances (Alg. 1 lines 8 and 13:
g = x_r)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

from ...compiled import CheckContext, PrimitiveKind
from ..report import Loc
from ..schema import skill as lang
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
            r.scalar(spec.position_tolerance, (*loc, "position_tolerance"), "positive"),
            r.scalar(spec.orientation_tolerance, (*loc, "orientation_tolerance"), "positive"),
        )

    def holds(self, ctx: CheckContext, state: Any) -> bool:
        x0, x1, x2 = ctx.x.tolist()
        g0, g1, g2 = ctx.goal_position.tolist()
        d0, d1, d2 = x0 - g0, x1 - g1, x2 - g2
        if d0 * d0 + d1 * d1 + d2 * d2 > self.position_tolerance**2:
            return False
        # the angle between two unit quaternions' rotations: 2 acos |⟨q, g⟩|
        w0, w1, w2, w3 = ctx.quat.tolist()
        h0, h1, h2, h3 = ctx.goal_quaternion.tolist()
        dot = abs(w0 * h0 + w1 * h1 + w2 * h2 + w3 * h3)
        return 2.0 * math.acos(min(dot, 1.0)) <= self.orientation_tolerance

    def describe(self) -> str:
        mm = f"{self.position_tolerance * 1000:g}"
        return f"arrived within {mm} mm, {self.orientation_tolerance:g} rad"


CONDITION = ArrivedCondition
