"""One primitive's policy P{ẋ_d, f_d} (eq. 17): its DMP motion (eqs. 3–7) and its force
profile (eqs. 8–9), evaluated every control step straight into the controller's input; a P1's
motion runs in guarded time near its goal (:mod:`~tactile_dsl.policy.approach`)."""

from __future__ import annotations

from ..compiled import CompiledPrimitive, FloatArray
from ..control.impedance import ControllerInput
from ..force.profile import PrimitiveForce
from ..motion.trajectory import PrimitiveMotion
from ..panda_limits import CONTROL_PERIOD_S
from .approach import GuardedTime

__all__ = ["PrimitivePolicy"]


class PrimitivePolicy:
    """Tables built once per primitive; ``activate`` at each start, ``command`` every step.

    ``measured_position`` (3,) [m], world: the caller's array holding the measured tip position
    x_r, kept current before each ``command``; the force model of eq. (8) is evaluated there.
    Without it, along the plan x_d (an open-loop replay; see :mod:`tactile_dsl.force.profile`).
    ``switched_by_contact``: f_d follows ``command``'s ``in_contact`` (eq. 9); False for the
    seed's Fig. 5 baseline, whose implicit force is part of the motion.
    """

    def __init__(
        self,
        primitive: CompiledPrimitive,
        dt: float = CONTROL_PERIOD_S,
        measured_position: FloatArray | None = None,
        *,
        switched_by_contact: bool = True,
    ) -> None:
        self.primitive = primitive
        self.motion = PrimitiveMotion(primitive.motion, dt)
        self.force = PrimitiveForce(primitive.force, switched_by_contact=switched_by_contact)
        self.guard = GuardedTime(primitive.approach, dt) if primitive.approach is not None else None
        self._x_r = measured_position
        self._k = 0  # the table row the last command used
        self._fresh = False  # True until the first command after an activation

    @property
    def duration(self) -> float:
        """λ of the primitive's motion [s]."""
        return self.primitive.motion.duration

    def activate(
        self,
        x0_position: FloatArray,
        x0_quaternion: FloatArray,
        task_position: FloatArray,
        task_quaternion: FloatArray,
        goal_position: FloatArray | None = None,
        goal_quaternion: FloatArray | None = None,
        first_contact: FloatArray | None = None,
    ) -> None:
        """Start the primitive from x0 (world); the goal overrides set g (Alg. 1 line 10);
        ``first_contact`` (world [m]): where the skill first made contact (x_zf's origin for a
        law measured from there)."""
        self.motion.activate(
            x0_position,
            x0_quaternion,
            task_position,
            task_quaternion,
            goal_position,
            goal_quaternion,
        )
        self.force.activate(task_position, task_quaternion, first_contact)
        if self.guard is not None:
            self.guard.reset()
        self._k = 0
        self._fresh = True  # the next command is the activation's own

    def command(
        self, t: float, tool_rotation: FloatArray, in_contact: bool, inp: ControllerInput
    ) -> int:
        """Write x_d, R_d, ẋ_d, ẍ_d and f_d at time ``t`` [s] since activation into ``inp``
        (called with increasing ``t``; f_d zero when not ``in_contact``, unless made not switched
        by contact); returns the table row used."""
        guard, motion = self.guard, self.motion
        # the activation's command fills only the rows it reads (the activation is inside the
        # cycle that makes it); the tables' next rows are filled once it is sent (prefetch)
        ahead = not self._fresh
        self._fresh = False
        if guard is None:
            k = motion.index(t)
            if ahead:
                motion.advance(k)
            motion.bind(k, inp)
        else:  # guarded time: the nearest row's R_d, the rest interpolated and scaled by ṡ
            s = guard.advance(t)
            k = motion.index(s)
            if ahead:
                motion.advance(k + 1)
            else:  # the rows k and k + 1 it interpolates between, in one fill
                motion.fill(k + 2)
            motion.bind(k, inp)
            motion.interpolate(s, guard.pos, guard.vel, guard.acc)
            guard.scale(motion.goal_position)
            inp.x_d, inp.v_d, inp.a_d = guard.pos, guard.vel, guard.acc
        x = inp.x_d if self._x_r is None else self._x_r
        self.force.evaluate(x, tool_rotation, in_contact, inp.f_d)
        self._k = k
        return k

    def prefetch(self) -> None:
        """Fill the table rows the next commands will read (a row per command at most, in
        guarded time less), so that ``command`` finds them filled: called once the command is
        sent and before the next state is read, the tables' fills stay out of the time from a
        state to its command."""
        self.motion.advance(self._k + 2)
