"""The plant of the blending tests: a test skill (P1 touch, P2 press, P3 lift, in a repeat
block), a fake controller, and scripted measurements fed to a :class:`Blender` at t = k / 1000 s."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np

from tactile_dsl.compiled import CompiledSkill, ControllerGains, PrimitiveKind
from tactile_dsl.control.impedance import ControllerInput
from tactile_dsl.geometry import quat_to_matrix
from tactile_dsl.policy.blending import Blender

TOUCH = """\
      - {when: force_above, threshold: 2.0}
      - {when: timeout, after: 1.0, then: fail}"""
PRESS = """\
      - {when: success}
      - {when: completed}
      - {when: contact_lost, then: touch, force_below: 1.0, min_duration: 0.02}
      - {when: timeout, after: 1.0, then: fail}"""
LIFT = """\
      - {when: arrived, position_tolerance: 0.002, orientation_tolerance: 0.05}
      - {when: timeout, after: 1.0, then: fail}"""
REPEAT = "repeat: {first: touch, last: lift, max_count: 3}\n"

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
X0 = np.array([0.0, 0.0, 0.05])  # where the skill starts [m]
PRESSING = np.array([0.0, 0.0, -5.0, 0.0, 0.0, 0.0])  # the measured wrench in contact [N]
MAKING = np.array([0.0, 0.0, -3.0, 0.0, 0.0, 0.0])  # above touch's 2 N threshold
LOST = np.array([0.0, 0.0, -0.5, 0.0, 0.0, 0.0])  # below contact_lost's 1 N
FREE = np.zeros(6)


def skill_text(touch: str = TOUCH, press: str = PRESS, lift: str = LIFT, tail: str = REPEAT) -> str:
    return f"""\
skill: blending_test
version: 1.0.0
description: Touch, press, lift.
robot: panda
tool: {{name: t, tip: [0, 0, 0.1], mass: 0.2}}
task_frame: {{name: plate, description: The plate.}}
gains:
  stiffness: {{translation: [1000, 1000, 1000], rotation: 50}}
  damping: {{ratio: 1.0}}
primitives:
  - id: touch
    kind: establish_contact
    motion: {{goal: {{position: [0.0, 0.0, -0.01]}}, duration: 0.5}}
    transitions:
{touch}
  - id: press
    kind: apply_force
    motion: {{offset: {{translation: [0.01, 0.0, 0.0]}}, duration: 0.2}}
    force: {{wrench: [0, 0, -5, 0, 0, 0]}}
    gains: {{stiffness: {{translation: [500, 500, 500], rotation: 30}}}}
    transitions:
{press}
  - id: lift
    kind: break_contact
    motion: {{offset: {{translation: [0, 0, 0.02]}}, duration: 0.3}}
    transitions:
{lift}
{tail}limits:
  max_contact_force: 15.0
  timeout: 60.0
success: {{kind: displacement, axis: [0, 0, -1], at_least: 0.03, from: origin, in_contact: true}}
"""


class FakeController:
    """What the blending uses of the controller: gains, the force integral, the force error."""

    def __init__(self) -> None:
        self.state = SimpleNamespace(force_error=0.0)
        self.gains: list[ControllerGains] = []  # as switched to
        self.prepared: list[ControllerGains] = []  # as worked out before the loop
        self.integral_resets = 0

    def set_gains(self, gains: ControllerGains) -> None:
        self.gains.append(gains)

    def prepare_gains(self, gains: ControllerGains) -> None:
        self.prepared.append(gains)

    def reset_force_integral(self) -> None:
        self.integral_resets += 1


class Plant:
    """Scripted measurements, fed to the blender at t = k / 1000 s (as the run loop does)."""

    def __init__(
        self,
        skill: CompiledSkill,
        task_position: Any = (0.0, 0.0, 0.0),
        task_quaternion: Any = IDENTITY,
    ) -> None:
        self.controller = FakeController()
        self.blender = Blender(
            skill,
            self.controller,  # type: ignore[arg-type]
            np.asarray(task_position, float),
            np.asarray(task_quaternion, float),
        )
        self.inp = ControllerInput()
        self.q = np.zeros(7)
        self.k = 0
        self.x = X0.copy()
        self.quat = IDENTITY.copy()
        self.blender.start(0.0, self.x.copy(), self.quat.copy(), self.q)

    @property
    def t(self) -> float:
        return self.k / 1000

    def step(
        self,
        wrench: Any = FREE,
        depth_cm: float | None = None,
        x: Any = None,
        quat: Any = None,
    ) -> bool:
        """One control step at the current time with these measurements; then the clock moves.
        ``depth_cm``: the tip that far below the task origin (what the test skill's sensed
        criterion counts, in contact, against its 30 mm), unless ``x`` is given."""
        if x is not None:
            self.x = np.asarray(x, float)
        elif depth_cm is not None:
            self.x = np.array([self.x[0], self.x[1], -depth_cm / 100.0])
        if quat is not None:
            self.quat = np.asarray(quat, float)
        running = self.blender.step(
            self.t,
            self.x.copy(),
            self.quat.copy(),
            quat_to_matrix(self.quat),
            self.q,
            np.asarray(wrench, float),
            self.inp,
        )
        self.k += 1
        return running

    def run(self, n: int, **measured: Any) -> list[bool]:
        return [self.step(**measured) for _ in range(n)]

    def until_switch(self, limit: int = 2000, **measured: Any) -> int:
        """Steps with these measurements until a transition is taken; returns its step k."""
        phases = len(self.blender.phases)
        for _ in range(limit):
            k = self.k
            if not self.step(**measured) or len(self.blender.phases) != phases:
                return k
        raise AssertionError("no transition")

    def history(self) -> list[tuple[str, int, float, float, str, int]]:
        return [(p.id, p.attempt, p.start_s, p.end_s, p.outcome, p.mu) for p in self.blender.phases]


def quat_about_z(angle: float) -> np.ndarray:
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def in_press(skill: CompiledSkill) -> Plant:
    """Contact made at k = 0: P2 active from t = 0."""
    plant = Plant(skill)
    assert plant.step(MAKING)
    assert plant.blender.primitive.id == "press"
    return plant


def lose_contact(plant: Plant) -> None:
    """In P2: press, then lose the contact until the transition is taken."""
    assert plant.blender.primitive.id == "press"
    plant.run(5, wrench=PRESSING)
    plant.until_switch(wrench=LOST)


def make_contact(plant: Plant) -> None:
    assert plant.blender.primitive.kind is PrimitiveKind.ESTABLISH_CONTACT
    plant.until_switch(wrench=MAKING)


def run_block(plant: Plant, depth_cm: float) -> bool:
    """Touch and press to completion with the tip ``depth_cm`` below the task origin, lift to
    its goal (out of contact): the criterion decides at the block's end."""
    plant.x = np.array([plant.x[0], plant.x[1], -depth_cm / 100.0])
    make_contact(plant)
    plant.until_switch(wrench=PRESSING)
    goal = plant.blender.policies[2].motion.goal_position.copy()
    plant.run(3, x=goal - [0.0, 0.0, 0.0025])  # 2.5 mm short
    return plant.step(x=goal + [0.0, 0.0015, 0.0])
