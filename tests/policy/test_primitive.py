"""A primitive's policy writes x_d, R_d, ẋ_d, ẍ_d and f_d into the controller's input."""

from __future__ import annotations

import numpy as np
import pytest

from tactile_dsl.control.impedance import ControllerInput
from tactile_dsl.geometry import quat_to_matrix
from tactile_dsl.language.compiler import load_skill
from tactile_dsl.policy.primitive import PrimitivePolicy

from ..conftest import ROOT, TURNING


def test_command_fills_the_controller_input() -> None:
    turn = load_skill(TURNING).primitive("turn")
    policy = PrimitivePolicy(turn)
    x0, q0 = np.array([0.45, 0.0, 0.3]), np.array([0.0, 1.0, 0.0, 0.0])
    policy.activate(x0, q0, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    inp = ControllerInput()
    k = policy.command(turn.motion.duration / 2, np.eye(3), True, inp)
    assert k == round(turn.motion.duration / 2 * 1000)
    np.testing.assert_allclose(inp.x_d, x0)  # the turn holds its position
    np.testing.assert_allclose(inp.R_d, quat_to_matrix(policy.motion.quaternion_at(k)))
    assert inp.v_d[5] > 0.5  # turning counter-clockwise about z at mid-stroke [rad/s]
    np.testing.assert_allclose(inp.f_d, [0, 0, -5.0, 0, 0, 0])
    policy.command(1.0, np.eye(3), False, inp)  # eq. 9: no contact, no force
    np.testing.assert_array_equal(inp.f_d, 0.0)


@pytest.mark.parametrize(("skill", "index"), [("turning", 1), ("press", 1), ("press", 0)])
def test_prefetched_rows_leave_the_commands_nothing_to_fill(skill: str, index: int) -> None:
    """With ``prefetch`` after every command (as the run loop calls it, between a command and
    the next state), ``command`` finds its rows filled: the tables' fills happen outside the
    time from a state to its command, and the activation's own command fills only the rows it
    reads (one, two in guarded time); the rows are those an unprefetched policy reads."""
    path = TURNING if skill == "turning" else ROOT / "skills" / "press.yaml"
    primitive = load_skill(path).primitives[index]
    eager, lazy = PrimitivePolicy(primitive), PrimitivePolicy(primitive)
    x0, q0 = np.array([0.45, 0.0, 0.3]), np.array([0.0, 1.0, 0.0, 0.0])
    for p in (eager, lazy):
        p.activate(x0, q0, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    a, b = ControllerInput(), ControllerInput()
    fills = 0
    for k in range(int(primitive.motion.duration * 1000) + 50):
        before = eager.motion.filled
        eager.command(k / 1000, np.eye(3), True, a)
        if k == 0:
            assert eager.motion.filled == (1 if primitive.approach is None else 2)
        else:
            assert eager.motion.filled == before, k  # nothing filled by the command
        eager.prefetch()
        fills += eager.motion.filled > before
        lazy.command(k / 1000, np.eye(3), True, b)
        for name in ("x_d", "R_d", "v_d", "a_d", "f_d"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-12)
    assert fills > 10


def test_the_baselines_force_is_not_switched_by_contact() -> None:
    """The seed's Fig. 5 baseline carries f_d in the set point, as part of the motion: a policy
    made not switched by contact writes f_d whatever contact the caller reports (eq. 9 off)."""
    turn = load_skill(TURNING).primitive("turn")
    policy = PrimitivePolicy(turn, switched_by_contact=False)
    policy.activate(
        np.zeros(3), np.array([0.0, 1.0, 0.0, 0.0]), np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    )
    inp = ControllerInput()
    for in_contact in (True, False):
        policy.command(1.0, np.eye(3), in_contact, inp)
        np.testing.assert_allclose(inp.f_d, [0, 0, -5.0, 0, 0, 0])


def test_the_blender_hands_its_contact_switching_to_every_primitive() -> None:
    from tactile_dsl.control.impedance import ImpedanceController
    from tactile_dsl.policy.blending import Blender
    from tactile_dsl.robot.panda import build_pinocchio

    skill = load_skill(TURNING)
    ctl = ImpedanceController(build_pinocchio(skill.tool), skill.primitives[0].gains)
    task = (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    for switched in (True, False):
        blender = Blender(skill, ctl, *task, contact_switched_force=switched)
        assert [p.force.switched_by_contact for p in blender.policies] == [switched] * 3
    assert Blender(skill, ctl, *task).contact_switched_force  # the framework's default
