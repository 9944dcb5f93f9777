"""What a transition condition of the skill language is: the run-time contract of
:class:`~tactile_dsl.compiled.Condition` (check, reset, description), plus the compile step
from its schema model and the checks of its meaning against the skill around it."""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Any, ClassVar, Self

from ...compiled import (
    CompiledLimits,
    Condition,
    ForceProfile,
    MotionPolicy,
    PrimitiveKind,
    Target,
)
from ..report import Loc
from ..resolve import Resolver
from ..schema import Skill

__all__ = ["CompilableCondition", "ConditionEnv"]


@dataclass(frozen=True, slots=True)
class ConditionEnv:
    """What a condition's compile step and checks may read: θ (and the report) through the
    resolver, the validated skill, and the primitive's compiled motion, force and limits."""

    resolver: Resolver
    model: Skill
    index: int  # the primitive's index in the skill
    motion: MotionPolicy
    force: ForceProfile
    limits: CompiledLimits


class CompilableCondition(Condition):
    """A condition the skill language compiles, keyed by ``when`` in the registry.

    ``kinds``: the primitive kinds whose transitions may use it. ``contact_loss``: the
    transition is a contact loss (eq. 20): μ = 0, g <- the last pose in contact, and its target
    an earlier establish_contact (by default the closest one, Alg. 1 line 10).
    """

    __slots__ = ()
    kinds: ClassVar[frozenset[PrimitiveKind]]
    contact_loss: ClassVar[bool] = False

    @classmethod
    @abc.abstractmethod
    def compile(cls, spec: Any, loc: Loc, env: ConditionEnv) -> Self:
        """The compiled parameters from ``spec``, this condition's validated schema model
        written at ``loc``; what is wrong is reported through ``env.resolver``."""

    def check_in_skill(self, env: ConditionEnv, target: Target, loc: Loc, implicit: bool) -> None:
        """Checks against the rest of the skill once the transition's target is known
        (``implicit``: the compiler added the transition). Default: none."""
