"""The compiled dynamics (pinocchio's algorithms in the compiled step) against pinocchio's Python
bindings at random states, with and without gravity, for a tool whose tip is turned; and the
controller's one-call step against its two-call step (Python dynamics, then the law)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from tactile_dsl.control.chain_dynamics import ChainDynamics, chain_supported
from tactile_dsl.control.impedance import ControllerInput, ImpedanceController
from tactile_dsl.errors import TskillError
from tactile_dsl.language.compiler import load_skill
from tactile_dsl.panda_limits import Q_MAX_RAD, Q_MIN_RAD
from tactile_dsl.robot.dynamics import PinocchioDynamics
from tactile_dsl.robot.panda import build_pinocchio

from ..conftest import ROOT

SKILL = load_skill(ROOT / "skills" / "lever_inclined.yaml")
# the lever's hook with its tip turned 30° about x and moved off the flange's axis
TOOL = dataclasses.replace(
    SKILL.tool,
    tip_position=np.array([0.01, -0.02, 0.18]),
    tip_orientation=np.array([np.cos(np.pi / 12), np.sin(np.pi / 12), 0.0, 0.0]),
)


@pytest.mark.parametrize("gravity", [True, False])
def test_chain_dynamics_equal_pinocchio_at_random_states(gravity: bool) -> None:
    dyn = ChainDynamics(build_pinocchio(TOOL), includes_gravity=gravity)
    ref = PinocchioDynamics(build_pinocchio(TOOL), includes_gravity=gravity)
    arrays = (dyn.M, dyn.bias, dyn.J, dyn.x, dyn.R)
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = rng.uniform(np.array(Q_MIN_RAD), np.array(Q_MAX_RAD))
        dq = rng.normal(size=7)
        dyn.update(q, dq)
        ref.update(q, dq)
        np.testing.assert_allclose(dyn.M, ref.M, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.bias, ref.bias, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dyn.J, ref.J, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.x, ref.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.R, ref.R, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(dyn.M, dyn.M.T)  # whole and symmetric
    # views of the compiled model's buffers, the same arrays throughout
    assert all(a is b for a, b in zip(arrays, (dyn.M, dyn.bias, dyn.J, dyn.x, dyn.R), strict=True))
    assert all(a.flags.c_contiguous and a.dtype == np.float64 for a in arrays)


def test_the_panda_is_a_chain_and_other_models_are_refused() -> None:
    robot = build_pinocchio(TOOL)
    assert chain_supported(robot.model)
    other = dataclasses.replace(robot, model=pin.buildSampleModelHumanoidRandom())
    assert not chain_supported(other.model)
    with pytest.raises(TskillError, match="7 revolute joints"):
        ChainDynamics(other)


def test_the_one_call_step_equals_the_two_call_step() -> None:
    """The controller with the compiled dynamics (one call) and with pinocchio's Python bindings
    (dynamics, then the law) command the same torques over a sequence, to 1e-12 of their
    size: the same algorithms, evaluated in the same order."""
    gains = SKILL.primitive(SKILL.primitives[1].id).gains
    fused = ImpedanceController(build_pinocchio(TOOL), gains)
    split = ImpedanceController(PinocchioDynamics(build_pinocchio(TOOL)), gains)
    assert isinstance(fused.dynamics, ChainDynamics)
    inp = ControllerInput()
    q0 = np.array([0.1, -0.4, 0.2, -2.1, 0.1, 1.9, 0.6])
    inp.q_posture[:] = q0
    rng = np.random.default_rng(2)
    for k in range(200):
        inp.q[:] = q0 + 0.05 * np.sin(0.01 * k + np.arange(7))
        inp.dq[:] = 0.5 * np.cos(0.01 * k + np.arange(7))
        inp.x_d[:] = fused.dynamics.x + rng.uniform(-0.01, 0.01, 3) if k else 0.0
        inp.f_d[:3] = [0.0, 0.0, -5.0] if k > 50 else 0.0
        inp.f_ext[:3] = [0.0, 0.0, -4.0 + rng.normal(0, 0.2)]
        a, b = fused.step(inp).copy(), split.step(inp).copy()
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * max(1.0, float(np.abs(b).max())))
        np.testing.assert_allclose(fused.state.x, split.state.x, rtol=0, atol=1e-12)
    c, d = fused.counters, split.counters
    assert (c.torque_clipped_steps, c.torque_rate_clipped_steps, c.nonfinite_steps) == (
        d.torque_clipped_steps,
        d.torque_rate_clipped_steps,
        d.nonfinite_steps,
    )
    assert c.torque_rate_clipped_steps > 0  # the limits were exercised too
