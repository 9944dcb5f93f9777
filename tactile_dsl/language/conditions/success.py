"""``success``: the skill's sensed success criterion holds (e.g. the screw has risen by its
thread's length under the bit): the blending advances it before the transitions are checked."""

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
        return ctx.success

    def describe(self) -> str:
        return "success criterion holds"


CONDITION = SuccessCondition
