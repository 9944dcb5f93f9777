"""What a success criterion of the skill language is: the run-time contract of
:class:`~tactile_dsl.compiled.Criterion` plus the compile step from its schema model, and the
one helper every kind shares: a task-frame axis, normalised at compile time and turned into
the world frame at the skill's start."""

from __future__ import annotations

import abc
import math
from typing import Any, Self

import numpy as np

from ...compiled import CheckContext, Criterion, FloatArray, frozen_array
from ..report import Loc
from ..resolve import Resolver
from ..schema.bounds import AXIS

__all__ = ["CompilableCriterion", "TaskAxis", "compile_axis"]


class CompilableCriterion(Criterion):
    """A criterion the skill language compiles, keyed by ``kind`` in the registry."""

    __slots__ = ()

    @classmethod
    @abc.abstractmethod
    def compile(cls, spec: Any, loc: Loc, resolver: Resolver) -> Self:
        """The compiled parameters from ``spec``, this criterion's validated schema model
        written at ``loc``; what is wrong is reported through ``resolver``."""


def compile_axis(resolver: Resolver, value: Any, loc: Loc) -> FloatArray:
    """(3,) the unit task-frame axis written at ``loc`` (a zero axis reported; NaN where it
    cannot be had)."""
    a = resolver.vector(value, 3, loc, AXIS)
    norm = float(np.linalg.norm(a))
    if not math.isnan(norm) and norm < 1e-9:
        resolver.error(loc, "the axis must not be zero")
        return frozen_array([0.0, 0.0, 1.0])
    return frozen_array(a / norm)


class TaskAxis:
    """A task-frame unit axis in the world frame (fixed at :meth:`set`) with the task origin,
    so that the tip's coordinate along it, a·(x − p) [m], and a vector's component along it
    are scalar arithmetic."""

    __slots__ = ("a0", "a1", "a2", "p0", "p1", "p2")  # a (world, unit), p (world) [m]

    def __init__(self) -> None:
        self.a0 = self.a1 = self.a2 = 0.0
        self.p0 = self.p1 = self.p2 = 0.0

    def set(self, axis: FloatArray, ctx: CheckContext) -> None:
        """``axis`` (3,) in the task frame, with the context's task frame (once per run)."""
        self.a0, self.a1, self.a2 = (ctx.task_rotation @ axis).tolist()
        self.p0, self.p1, self.p2 = ctx.task_position.tolist()

    def coordinate(self, x: FloatArray) -> float:
        """a·(x − p) [m] of a world point ``x`` (3,)."""
        return (
            self.a0 * (float(x[0]) - self.p0)
            + self.a1 * (float(x[1]) - self.p1)
            + self.a2 * (float(x[2]) - self.p2)
        )

    def component(self, v: FloatArray) -> float:
        """a·v of the first three elements of a world vector ``v``."""
        return self.a0 * float(v[0]) + self.a1 * float(v[1]) + self.a2 * float(v[2])
