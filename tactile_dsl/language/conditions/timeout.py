"""``timeout``: the primitive ran longer than ``after``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from ...compiled import CheckContext, PrimitiveKind
from ..report import Loc
from ..schema import skill as lang
from ..schema.bounds import TIMEOUT_S
from .base import CompilableCondition, ConditionEnv

__all__ = ["CONDITION", "TimeoutCondition"]


@dataclass(frozen=True, slots=True)
class TimeoutCondition(CompilableCondition):
    when: ClassVar[str] = "timeout"
    kinds: ClassVar[frozenset[PrimitiveKind]] = frozenset(PrimitiveKind)

    after: float  # time since the primitive's activation [s]

    @classmethod
    def compile(cls, spec: lang.Timeout, loc: Loc, env: ConditionEnv) -> TimeoutCondition:
        after = env.resolver.scalar(spec.after, (*loc, "after"), TIMEOUT_S)
        if after < env.motion.duration:
            env.resolver.warn(
                (*loc, "after"),
                f"the timeout ({after:g} s) is shorter than the motion ({env.motion.duration:g} s)",
            )
        return cls(after)

    def holds(self, ctx: CheckContext, state: Any) -> bool:
        return ctx.tau >= self.after

    def describe(self) -> str:
        return f"timeout after {self.after:g} s"


CONDITION = TimeoutCondition
