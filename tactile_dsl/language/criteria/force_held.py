"""``force_held``: the measured force f (the tool's, along a task-frame axis, or its
magnitude) at least F [N] (with a tolerance: |f − F| within it) without a break for T [s]."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from ...compiled import CheckContext, CriterionState, FloatArray
from ..report import Loc
from ..resolve import Resolver
from ..schema import skill as lang
from ..schema.bounds import FORCE_N, HOLD_S
from .base import CompilableCriterion, TaskAxis, compile_axis

__all__ = ["CRITERION", "ForceHeldCriterion", "ForceHeldState"]


class ForceHeldState(CriterionState):
    """The axis in the world, and when the force last came into its band (None: it is not in
    it) [s]; ``value`` is the longest time it was held [s]."""

    __slots__ = ("frame", "since")

    def __init__(self) -> None:
        super().__init__()
        self.frame = TaskAxis()
        self.since: float | None = None


@dataclass(frozen=True, slots=True)
class ForceHeldCriterion(CompilableCriterion):
    kind: ClassVar[str] = "force_held"
    unit: ClassVar[str] = "s"

    at_least: float  # [N]
    tolerance: float | None  # [N]: |f − at_least| within it; None: any f ≥ at_least
    duration: float  # [s]
    axis: FloatArray | None  # (3,) unit, task frame; None: the force's magnitude

    @classmethod
    def compile(cls, spec: lang.ForceHeld, loc: Loc, resolver: Resolver) -> ForceHeldCriterion:
        r = resolver
        return cls(
            r.scalar(spec.at_least, (*loc, "at_least"), FORCE_N),
            None
            if spec.tolerance is None
            else r.scalar(spec.tolerance, (*loc, "tolerance"), FORCE_N),
            r.scalar(spec.duration, (*loc, "duration"), HOLD_S),
            None if spec.axis is None else compile_axis(r, spec.axis, (*loc, "axis")),
        )

    @property
    def target(self) -> float:
        return self.duration

    def new_state(self) -> ForceHeldState:
        return ForceHeldState()

    def reset(self, state: ForceHeldState, ctx: CheckContext) -> None:
        state.holds, state.value, state.since = False, -math.inf, None
        if self.axis is not None:
            state.frame.set(self.axis, ctx)

    def update(self, state: ForceHeldState, ctx: CheckContext) -> bool:
        if state.holds:
            return True
        f = ctx.force if self.axis is None else state.frame.component(ctx.wrench)
        tol = self.tolerance
        if (f < self.at_least) if tol is None else (abs(f - self.at_least) > tol):
            state.since = None
            return False
        if state.since is None:
            state.since = ctx.t
        held = ctx.t - state.since
        if held > state.value:
            state.value = held
        state.holds = held >= self.duration
        return state.holds

    def describe(self) -> str:
        along = (
            "force"
            if self.axis is None
            else "force along [" + ", ".join(f"{round(a, 3):g}" for a in self.axis) + "]"
        )
        if self.tolerance is None:
            return f"{along} at least {self.at_least:g} N held {self.duration:g} s"
        return f"{along} {self.at_least:g} ± {self.tolerance:g} N held {self.duration:g} s"


CRITERION = ForceHeldCriterion
