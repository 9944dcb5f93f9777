"""``success``: the skill's success criterion holds (e.g. the screw is out). Only in a skill
that has one: without a criterion a skill succeeds when its primitives complete, and nothing
could make this transition fire."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from ...compiled import CheckContext, PrimitiveKind
from ..report import Loc
from ..schema import skill as lang
from .base import CompilableCondition, ConditionEnv

__all__ = ["CONDITION", "SuccessCondition"]


@dataclass(frozen=True, slots=True)
class SuccessCondition(CompilableCondition):
    when: ClassVar[str] = "success"
    kinds: ClassVar[frozenset[PrimitiveKind]] = frozenset({PrimitiveKind.APPLY_FORCE})

    @classmethod
    def compile(cls, spec: lang.SuccessReached, loc: Loc, env: ConditionEnv) -> SuccessCondition:
        if env.model.success is None:
            env.resolver.error(
                (*loc, "when"),
                "the skill has no success criterion (`success`) for this transition to check; "
                "without one the skill succeeds when its primitives complete",
            )
        return cls()

    def holds(self, ctx: CheckContext, state: Any) -> bool:
        return ctx.metric >= ctx.success_at_least

    def describe(self) -> str:
        return "success criterion holds"


CONDITION = SuccessCondition
