"""``force_above``: the contact force exceeds a threshold, its magnitude or its component along
a task-frame axis: contact is established."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ...compiled import CheckContext, FloatArray, PrimitiveKind, frozen_array
from ..report import Loc
from ..schema import skill as lang
from ..schema.bounds import FORCE_N
from .base import CompilableCondition, ConditionEnv

__all__ = ["CONDITION", "ForceAboveCondition", "WorldAxis"]


class WorldAxis:
    """Run-time state: the axis in the world frame, fixed at activation [-]."""

    __slots__ = ("a0", "a1", "a2")

    def __init__(self) -> None:
        self.a0 = self.a1 = self.a2 = 0.0


@dataclass(frozen=True, slots=True)
class ForceAboveCondition(CompilableCondition):
    when: ClassVar[str] = "force_above"
    kinds: ClassVar[frozenset[PrimitiveKind]] = frozenset(
        {PrimitiveKind.ESTABLISH_CONTACT, PrimitiveKind.APPLY_FORCE}
    )

    threshold: float  # [N]
    axis: FloatArray | None  # (3,) unit, task frame; None: the force's magnitude

    @classmethod
    def compile(cls, spec: lang.ForceAbove, loc: Loc, env: ConditionEnv) -> ForceAboveCondition:
        r, limits = env.resolver, env.limits
        threshold = r.scalar(spec.threshold, (*loc, "threshold"), FORCE_N)
        if threshold >= limits.max_contact_force:
            r.error(
                (*loc, "threshold"),
                f"{threshold:g} N is not below limits.max_contact_force "
                f"({limits.max_contact_force:g} N): the limit would stop the skill first",
            )
        axis: FloatArray | None = None
        if spec.axis is not None:
            a = r.vector(spec.axis, 3, (*loc, "axis"))
            norm = float(np.linalg.norm(a))
            if not math.isnan(norm) and norm < 1e-9:
                r.error((*loc, "axis"), "the axis must not be zero")
            else:
                axis = frozen_array(a / norm)
        return cls(threshold, axis)

    def new_state(self) -> WorldAxis:
        return WorldAxis()

    def reset(self, state: WorldAxis, ctx: CheckContext) -> None:
        if self.axis is not None:
            state.a0, state.a1, state.a2 = (ctx.task_rotation @ self.axis).tolist()

    def holds(self, ctx: CheckContext, state: WorldAxis) -> bool:
        if self.axis is None:
            return ctx.force > self.threshold
        w = ctx.wrench  # the force the tool exerts, along the axis
        return bool(state.a0 * w[0] + state.a1 * w[1] + state.a2 * w[2] > self.threshold)

    def describe(self) -> str:
        if self.axis is None:
            return f"force above {self.threshold:g} N"
        along = ", ".join(f"{round(a, 3):g}" for a in self.axis)
        return f"force above {self.threshold:g} N along [{along}]"


CONDITION = ForceAboveCondition
