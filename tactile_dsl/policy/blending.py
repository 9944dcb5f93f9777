"""The blending strategy of the seed's Alg. 1 and eqs. (17)–(20): which primitive runs, and how
x0 and g are updated as the skill goes.

ξ^c = Σ_m μ_m P{ẋ_d, f_d}_m (eq. 17): one primitive is active at a time; when its transition
fires, μ records the outcome (1: it succeeded, 0: it is repeated) and the next one starts.

- P1 (establish contact) runs until arrived (g = x_r) or until its contact force threshold is
  met; then μ = 1 and x0 ← x_r for the next primitive (Alg. 1 line 8, eq. 20 first case).
- P2 (apply force) runs until the motion and force profile is achieved (μ = 1, x0 ← x_r, line
  11). On contact loss (eq. 20 second case: f_extᵀ x̃ > 0, the tool moving on along the force
  direction as the contact force vanishes; detected as the force staying below a threshold for a
  debounce time) μ = 0, g ← the last pose in contact (g = x_r | f_ext ≠ 0), and P1 repeats
  (line 10); we put that g 2 mm further along the last contact force, so that P1 presses and
  meets its contact threshold when the workpiece is back, rather than merely touching it.
  ρ_frc (eq. 16) has begun to fade the force as the tool moved on, and eq. (9)'s switch
  (:class:`~tactile_dsl.policy.contact_switch.ContactSwitch`) takes f_d away within a few
  milliseconds of the measured force falling below the primitive's contact-loss threshold,
  long before the debounced loss is declared.
- P3 (break contact) runs until arrived (line 13).
- A repeated block runs again until the success criterion holds, at most ``max_count`` times,
  then ``after_success`` times more (a margin for what the sensing cannot resolve).
  The criterion is the skill's sensed one (:class:`~tactile_dsl.compiled.Criterion`), advanced
  every step from the measured tip pose, in the task frame the policy was given, the measured
  wrench and eq. (9)'s contact switch, before the transitions are checked: what a robot can
  decide on, so the same skill stops its repeats on a Panda as in the simulation.
- A skill without a success criterion succeeds when its primitives complete: its last
  primitive ends without a ``fail`` (a repeated block then runs its ``max_count`` times).

Every step, before the active primitive is evaluated, the measured tip position x_r (world,
(3,) [m]) is copied into one buffer that every primitive's policy reads: a virtual-stiffness
profile evaluates eq. (8), f_d = Ω (x_zf − x_r), bounded by its ``max_force``, at x_r, not at
the plan x_d, so that the press responds to where the workpiece holds the tool.

Every primitive starts from the measured pose (x0 ← x_r). At a switch the desired wrench
cross-fades (a cosine over :data:`FORCE_BLEND_S`) from the outgoing primitive's last f_d to the
incoming one's, so that the force is faded out after a contact loss or at the end of P2
rather than stepped (entering P2 from a force-free P1, f_d takes over from the impedance's
push directly); the controller's torque-rate limit bounds whatever remains. The blending owns
nothing numeric: the tables and the force law are the primitives' policies
(:class:`~tactile_dsl.policy.primitive.PrimitivePolicy`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..compiled import (
    CheckContext,
    CompiledPrimitive,
    CompiledSkill,
    CompiledTransition,
    Condition,
    FloatArray,
    PrimitiveKind,
    Target,
)
from ..control.impedance import ControllerInput, ImpedanceController
from ..geometry import quat_to_matrix
from .contact_switch import ContactSwitch
from .primitive import PrimitivePolicy

__all__ = ["NO_CRITERION_REASON", "Blender", "PhaseRecord"]

CONTACT_FORCE_N = 1.0  # a pose counts as "in contact" above this force, for g = x_r | f_ext ≠ 0
MAX_LOSSES_IN_A_ROW = 5  # contact lost this often without a P2 completing: the skill fails
FORCE_BLEND_S = 0.1  # the desired force cross-fades from one primitive to the next over this [s]
LOSS_BLEND_S = 0.02  # ... and after a contact loss, when there is nothing left to press on [s]
LOSS_GOAL_DEPTH = 0.002  # g after a loss: the last contact pose, this far into the surface [m]
# the reason a skill without a success criterion reports when it succeeded
NO_CRITERION_REASON = "all primitives completed (the skill has no success criterion)"


@dataclass
class PhaseRecord:
    """One activation of a primitive, for the run's summary."""

    id: str
    kind: str
    start_s: float
    end_s: float = math.nan
    attempt: int = 1
    outcome: str = ""  # the transition that ended it: 'arrived', 'contact_lost', ...
    mu: int = 1


@dataclass
class Blender:
    """Runs a compiled skill's primitives against a controller, one ``step`` per control period.

    ``contact_switched_force``: eq. (9), f_d switched by contact (the framework); False for the
    seed's Fig. 5 baseline (impedance control alone), whose f_d is carried by the set point as
    part of the motion: its primitives' f_d then acts whatever contact the step reports."""

    skill: CompiledSkill
    controller: ImpedanceController
    task_position: FloatArray
    task_quaternion: FloatArray
    contact_switched_force: bool = True
    policies: list[PrimitivePolicy] = field(init=False)
    index: int = field(init=False, default=0)
    status: Literal["running", "success", "failed"] = field(init=False, default="running")
    reason: str = field(init=False, default="")
    mu: int = field(init=False, default=1)
    blocks_done: int = field(init=False, default=0)
    blocks_after_success: int = field(init=False, default=0)  # run once the criterion held
    attempts: list[int] = field(init=False)
    phases: list[PhaseRecord] = field(init=False, default_factory=list)
    contact_losses: list[float] = field(init=False, default_factory=list)
    recoveries: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        switched = self.contact_switched_force
        # the measured tip position, where the primitives evaluate their force model (eq. 8)
        self._x_r = np.zeros(3)
        self.policies = [
            PrimitivePolicy(p, measured_position=self._x_r, switched_by_contact=switched)
            for p in self.skill.primitives
        ]
        # eq. (9)'s threshold per primitive: where its contact_lost counts contact as lost
        self._lost_below = [
            min(
                (b for tr in p.transitions if (b := tr.condition.lost_below()) is not None),
                default=CONTACT_FORCE_N,
            )
            for p in self.skill.primitives
        ]
        for p in self.skill.primitives:  # each primitive's gains worked out before the loop
            self.controller.prepare_gains(p.gains)
        self._switch = ContactSwitch()
        self.attempts = [0] * len(self.skill.primitives)
        self._t0 = 0.0
        self._blend_s = FORCE_BLEND_S
        # per primitive, its transitions with their conditions and the conditions' run-time
        # states (made once, reset at each activation): what a step checks, in order
        self._checks: list[tuple[tuple[CompiledTransition, Condition, Any], ...]] = [
            tuple((tr, tr.condition, tr.condition.new_state()) for tr in p.transitions)
            for p in self.skill.primitives
        ]
        self._last_contact = np.zeros(3)
        self._fd_from = np.zeros(6)  # f_d when the current primitive took over [N, Nm]
        self._fd_last = np.zeros(6)
        self._fd_fade = np.zeros(6)  # the outgoing share of the cross-fade
        self._blend = False
        self._last_contact_q = np.array([1.0, 0.0, 0.0, 0.0])
        self._last_contact_n = np.zeros(3)  # direction of the last contact force
        self._have_contact = False
        self._first_contact = np.zeros(3)  # world [m], set when the first P2 starts
        self._made_contact = False
        self._recovering = False
        self._losses_in_a_row = 0
        self._q7_start = 0.0
        self._ctx = CheckContext(
            task_position=np.array(self.task_position, dtype=float),
            task_rotation=quat_to_matrix(self.task_quaternion),
        )
        # the sensed success criterion's state (None: the skill has no criterion)
        crit = self.skill.success
        self.criterion = None if crit is None else crit.new_state()
        self._crit = crit

    # ------------------------------------------------------------------ starting primitives

    def start(self, t: float, x: FloatArray, quat: FloatArray, q: FloatArray) -> None:
        ctx = self._ctx
        ctx.t, ctx.x, ctx.quat = t, x, quat
        if self.skill.success is not None and self.criterion is not None:
            self.skill.success.reset(self.criterion, ctx)
        self._activate(0, t, x, quat, q)

    def _activate(
        self,
        i: int,
        t: float,
        x: FloatArray,
        quat: FloatArray,
        q: FloatArray,
        goal: FloatArray | None = None,
        goal_q: FloatArray | None = None,
        after_loss: bool = False,
    ) -> None:
        p = self.skill.primitives[i]
        self.index = i
        self._t0 = t
        self.attempts[i] += 1
        pol = self.policies[i]
        if p.kind is PrimitiveKind.APPLY_FORCE and not self._made_contact:
            # the skill's first contact: x0 of its first P2 (Alg. 1 line 8)
            self._first_contact[:] = x
            self._made_contact = True
        pol.activate(
            x, quat, self.task_position, self.task_quaternion, goal, goal_q, self._first_contact
        )
        ctx = self._ctx
        ctx.duration = p.motion.duration
        ctx.goal_position = pol.motion.goal_position
        ctx.goal_quaternion = pol.motion.goal_quaternion
        for _, condition, state in self._checks[i]:
            condition.reset(state, ctx)
        self.controller.set_gains(p.gains)
        self.controller.reset_force_integral()
        self._switch.reset(self._lost_below[i], self._ctx.force)
        self._q7_start = float(q[6])
        # the cross-fade runs from the outgoing primitive's f_d; after a force-free P1 there is
        # nothing to fade (its push was the impedance's, and the new f_d takes over from it)
        self._blend = bool(self._fd_last[:3] @ self._fd_last[:3] > 1e-12)
        self._fd_from[:] = self._fd_last
        # after a contact loss there is nothing to press on (eq. 9): the force goes in 20 ms
        self._blend_s = LOSS_BLEND_S if after_loss else FORCE_BLEND_S
        self.phases.append(PhaseRecord(p.id, p.kind.value, t, attempt=self.attempts[i]))

    @property
    def primitive(self) -> CompiledPrimitive:
        return self.skill.primitives[self.index]

    # ------------------------------------------------------------------ the step

    def step(
        self,
        t: float,
        x: FloatArray,
        quat: FloatArray,
        rot: FloatArray,
        q: FloatArray,
        wrench: FloatArray,
        inp: ControllerInput,
    ) -> bool:
        """Advance the success criterion and check the transitions at time ``t`` [s] with the
        measured tip pose (world), joint angles and contact wrench (world, what the tool
        exerts); then write the active primitive's command into ``inp``. Returns False once
        the skill has ended."""
        self._x_r[:] = x
        force = math.sqrt(wrench[0] ** 2 + wrench[1] ** 2 + wrench[2] ** 2)
        if force > CONTACT_FORCE_N:
            self._last_contact[:] = x
            self._last_contact_q[:] = quat
            self._last_contact_n[:] = wrench[:3]
            self._last_contact_n /= force
            self._have_contact = True
        tau = t - self._t0
        ctx = self._ctx
        ctx.tau = tau
        ctx.t = t
        ctx.x = x
        ctx.quat = quat
        ctx.wrench = wrench
        ctx.force = force
        ctx.force_error = self.controller.state.force_error
        # eq. 9's switch sees this step's force before the transitions do (an activation they
        # cause resets it to the force now)
        switch = self._switch
        switch.update(force)
        ctx.in_contact = switch.contact
        if self._crit is not None and self.criterion is not None:
            ctx.success = self._crit.update(self.criterion, ctx)
        for tr, condition, state in self._checks[self.index]:
            if condition.holds(ctx, state):
                self._take(tr, t, x, quat, q)
                if self.status != "running":
                    return False
                tau = 0.0
                break
        pol = self.policies[self.index]
        c = switch.gain if self.contact_switched_force else 1.0
        k = pol.command(tau, rot, c > 0.0, inp)
        if self._blend and tau < self._blend_s:
            w = 0.5 - 0.5 * math.cos(math.pi * tau / self._blend_s)
            inp.f_d *= w
            np.multiply(self._fd_from, 1.0 - w, out=self._fd_fade)
            inp.f_d += self._fd_fade
        if c < 1.0:
            inp.f_d *= c
        self._fd_last[:] = inp.f_d
        inp.q_posture[6] = self._q7_start + pol.motion.tool_turn_at(k)
        return True

    def _take(
        self,
        tr: CompiledTransition,
        t: float,
        x: FloatArray,
        quat: FloatArray,
        q: FloatArray,
    ) -> None:
        rec = self.phases[-1]
        rec.end_s, rec.outcome, rec.mu = t, tr.name, tr.mu
        self.mu = tr.mu
        if tr.contact_loss:
            self.contact_losses.append(t)
            self._recovering = True
            self._losses_in_a_row += 1
            if self._losses_in_a_row >= MAX_LOSSES_IN_A_ROW:
                self.status = "failed"
                self.reason = (
                    f"{self.primitive.id}: contact lost {self._losses_in_a_row} times in a row; "
                    "re-establishing it did not hold"
                )
                return
        elif self.primitive.kind is PrimitiveKind.APPLY_FORCE:
            self._losses_in_a_row = 0
        elif (
            self._recovering
            and self.primitive.kind is PrimitiveKind.ESTABLISH_CONTACT
            and tr.target.kind == "primitive"
            and self.skill.primitives[tr.target.index].kind is PrimitiveKind.APPLY_FORCE
        ):  # a recovery: contact established again (the last of staged P1s, into a P2)
            self._recovering = False
            self.recoveries += 1
        target = self._resolve(tr.target)
        if target.kind == "fail":
            self.status = "failed"
            self.reason = self.reason or f"{self.primitive.id}: {tr.name}"
            return
        if target.kind == "end":
            if self.criterion is None:  # no criterion: the primitives completing is success
                self.status = "success"
                self.reason = NO_CRITERION_REASON
                return
            ok = self.criterion.holds
            self.status = "success" if ok else "failed"
            if not ok:
                self.reason = f"all primitives ran, but {self._not_held()}"
            return
        if tr.contact_loss and tr.resume_at_contact and self._have_contact:
            # Alg. 1 line 10: g ← the last pose in contact, position and orientation; the
            # position LOSS_GOAL_DEPTH further along the last contact force, so that the repeated
            # P1 presses (and meets its force threshold) rather than merely touches when the
            # workpiece is back
            goal = self._last_contact + LOSS_GOAL_DEPTH * self._last_contact_n
            self._activate(
                target.index, t, x, quat, q, goal, self._last_contact_q.copy(), after_loss=True
            )
        else:
            self._activate(target.index, t, x, quat, q, after_loss=tr.contact_loss)

    def _not_held(self) -> str:
        c = self.skill.success
        assert c is not None
        assert self.criterion is not None
        return (
            f"the success criterion did not hold ({c.describe()}: reached "
            f"{self.criterion.value:.4g} {c.unit} of {c.target:g})"
        )

    def _resolve(self, target: Target) -> Target:
        if target.kind != "repeat":
            return target
        r = self.skill.repeat
        assert r is not None
        self.blocks_done += 1
        after = (
            Target("primitive", r.last + 1)
            if r.last + 1 < len(self.skill.primitives)
            else Target("end")
        )
        if self.criterion is not None and self.criterion.holds:
            if self.blocks_after_success < r.after_success:
                self.blocks_after_success += 1
                return Target("primitive", r.first)
            return after
        if self.blocks_done < r.max_count:
            return Target("primitive", r.first)
        if self.criterion is None:  # no criterion to wait for: the block ran max_count times
            return after
        self.reason = f"the repeated block ran {r.max_count} times and {self._not_held()}"
        return Target("fail")

    def prefetch(self) -> None:
        """Between cycles: the active primitive's next table rows (see
        :meth:`~tactile_dsl.policy.primitive.PrimitivePolicy.prefetch`)."""
        if self.status == "running":
            self.policies[self.index].prefetch()

    def fail(self, t: float, reason: str) -> None:
        """End the skill from outside (a limit, the skill's timeout)."""
        if self.phases:
            self.phases[-1].end_s = t
            self.phases[-1].outcome = "aborted"
        self.status = "failed"
        self.reason = reason

    def finish_phase(self, t: float) -> None:
        if self.phases and math.isnan(self.phases[-1].end_s):
            self.phases[-1].end_s = t
