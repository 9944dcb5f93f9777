"""Success criteria the robot senses: one module per kind, and the registry keyed by ``kind``.

A criterion is a frozen dataclass of its compiled parameters with its compile step from its
schema model, its preallocated run-time state and its once-per-cycle update
(:class:`~tactile_dsl.language.criteria.base.CompilableCriterion`). It reads only what a real
Panda measures (the tip pose in the perceived task frame, the estimated wrench, eq. 9's
contact switch). Adding one: its model in ``language/schema/skill.py`` (a member of the
``SuccessCriterion`` union), and a module here that defines it and names it ``CRITERION``.
"""

from __future__ import annotations

from .base import CompilableCriterion, TaskAxis
from .registry import CRITERIA, compile_criterion

__all__ = ["CRITERIA", "CompilableCriterion", "TaskAxis", "compile_criterion"]
