"""``pose_reached``: the tool tip reached a task-frame position, and optionally orientation,
within tolerances. ``value`` is the least distance [m] from the position seen so far (with
an orientation: while the orientation was within its tolerance)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ...compiled import CheckContext, CriterionState, FloatArray, frozen_array
from ...geometry import quat_angle, quat_from_matrix, quat_mul
from ..report import Loc
from ..resolve import Resolver
from ..schema import skill as lang
from ..schema.bounds import ORIENTATION_TOLERANCE_RAD, POSITION_M, POSITION_TOLERANCE_M
from .base import CompilableCriterion

__all__ = ["CRITERION", "PoseReachedCriterion", "PoseReachedState"]


class PoseReachedState(CriterionState):
    """The goal in the world frame, fixed at the skill's start: position (g0, g1, g2) [m] and
    orientation ``goal_q`` (4,) (w, x, y, z)."""

    __slots__ = ("g0", "g1", "g2", "goal_q")

    def __init__(self) -> None:
        super().__init__()
        self.g0 = self.g1 = self.g2 = 0.0
        self.goal_q = np.array([1.0, 0.0, 0.0, 0.0])  # (4,)


@dataclass(frozen=True, slots=True)
class PoseReachedCriterion(CompilableCriterion):
    kind: ClassVar[str] = "pose_reached"
    unit: ClassVar[str] = "m"

    position: FloatArray  # (3,) task frame [m]
    position_tolerance: float  # [m]
    orientation: FloatArray | None  # (4,) task frame (w, x, y, z); None: any
    orientation_tolerance: float  # [rad]

    @classmethod
    def compile(cls, spec: lang.PoseReached, loc: Loc, resolver: Resolver) -> PoseReachedCriterion:
        r = resolver
        return cls(
            frozen_array(r.vector(spec.position, 3, (*loc, "position"), POSITION_M)),
            r.scalar(spec.position_tolerance, (*loc, "position_tolerance"), POSITION_TOLERANCE_M),
            None
            if spec.orientation is None
            else frozen_array(r.orientation(spec.orientation, (*loc, "orientation"))),
            r.scalar(
                spec.orientation_tolerance,
                (*loc, "orientation_tolerance"),
                ORIENTATION_TOLERANCE_RAD,
            ),
        )

    @property
    def target(self) -> float:
        return self.position_tolerance

    def new_state(self) -> PoseReachedState:
        return PoseReachedState()

    def reset(self, state: PoseReachedState, ctx: CheckContext) -> None:
        state.holds, state.value = False, math.inf
        g = ctx.task_position + ctx.task_rotation @ self.position
        state.g0, state.g1, state.g2 = g.tolist()
        if self.orientation is not None:
            # the task frame's orientation from its rotation matrix (once per run)
            state.goal_q[:] = quat_mul(quat_from_matrix(ctx.task_rotation), self.orientation)

    def update(self, state: PoseReachedState, ctx: CheckContext) -> bool:
        if state.holds:
            return True
        if (
            self.orientation is not None
            and quat_angle(ctx.quat, state.goal_q) > self.orientation_tolerance
        ):
            return False
        x = ctx.x
        d0, d1, d2 = float(x[0]) - state.g0, float(x[1]) - state.g1, float(x[2]) - state.g2
        d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if d < state.value:
            state.value = d
        state.holds = d <= self.position_tolerance
        return state.holds

    def describe(self) -> str:
        at = "[" + ", ".join(f"{v:g}" for v in self.position) + "]"
        text = f"tip within {self.position_tolerance * 1000:g} mm of {at} m"
        if self.orientation is not None:
            text += f", oriented within {self.orientation_tolerance:g} rad"
        return text


CRITERION = PoseReachedCriterion
