"""Transition conditions: one module per condition, and the registry keyed by ``when``.

A condition is a frozen dataclass of its compiled parameters with its compile step from its
schema model, its run-time check and reset, and its description
(:class:`~tactile_dsl.language.conditions.base.CompilableCondition`). Adding one: its model in
``language/schema/skill.py`` (a member of the ``Transition`` union), and a module here that
defines it and names it ``CONDITION`` (the registry finds it; nothing else lists it).
"""

from __future__ import annotations

from .base import CompilableCondition, ConditionEnv
from .registry import CONDITIONS, conditions_for

__all__ = ["CONDITIONS", "CompilableCondition", "ConditionEnv", "conditions_for"]
