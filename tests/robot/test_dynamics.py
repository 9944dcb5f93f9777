"""The controller's dynamics: pinocchio's frame Jacobian, bias torques with and without gravity,
and the tip's pose, in arrays that every update overwrites in place."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tactile_dsl.language.compiler import load_skill
from tactile_dsl.panda_limits import Q_MAX_RAD, Q_MIN_RAD
from tactile_dsl.robot.dynamics import PinocchioDynamics
from tactile_dsl.robot.panda import build_pinocchio

from ..conftest import ROOT

TOOL = load_skill(ROOT / "skills" / "lever_inclined.yaml").tool


@pytest.mark.parametrize("gravity", [True, False])
def test_pinocchio_dynamics_equal_pinocchio_at_random_states(gravity: bool) -> None:
    dyn = PinocchioDynamics(build_pinocchio(TOOL), includes_gravity=gravity)
    ref = build_pinocchio(TOOL)
    arrays = (dyn.M, dyn.bias, dyn.x, dyn.R)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(np.array(Q_MIN_RAD), np.array(Q_MAX_RAD))
        dq = rng.normal(size=7)
        dyn.update(q, dq)
        m, d = ref.model, ref.data
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacement(m, d, ref.tip_frame)
        J = pin.getFrameJacobian(m, d, ref.tip_frame, pin.LOCAL_WORLD_ALIGNED)
        M = pin.crba(m, d, q)
        bias = pin.rnea(m, d, q, dq, np.zeros(7))  # C q̇ + g
        if not gravity:
            bias = bias - pin.computeGeneralizedGravity(m, d, q)
        np.testing.assert_allclose(dyn.J, J, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.M, M, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.bias, bias, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dyn.x, d.oMf[ref.tip_frame].translation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.R, d.oMf[ref.tip_frame].rotation, rtol=0, atol=1e-12)
    # the same arrays throughout (the controller holds references to them; J it reads anew)
    assert all(a is b for a, b in zip(arrays, (dyn.M, dyn.bias, dyn.x, dyn.R), strict=True))


def test_the_jacobian_moves_the_tip_as_the_kinematics_do() -> None:
    dyn = PinocchioDynamics(build_pinocchio(TOOL))
    q = np.array([0.1, -0.4, 0.2, -2.1, 0.1, 1.9, 0.6])
    dq = np.array([0.3, -0.2, 0.1, 0.4, -0.3, 0.2, 0.5])
    h = 1e-6
    dyn.update(q - h * dq, dq)
    x0, r0 = dyn.x.copy(), dyn.R.copy()
    dyn.update(q + h * dq, dq)
    x1, r1 = dyn.x.copy(), dyn.R.copy()
    dyn.update(q, dq)
    twist = dyn.J @ dq
    np.testing.assert_allclose(twist[:3], (x1 - x0) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(twist[3:], pin.log3(r1 @ r0.T) / (2 * h), atol=1e-7)


def test_a_controller_refuses_dynamics_with_the_other_gravity() -> None:
    from tactile_dsl.control.impedance import ImpedanceController
    from tactile_dsl.errors import TskillError

    skill = load_skill(ROOT / "skills" / "unscrew.yaml")
    with pytest.raises(TskillError, match="include gravity; the controller leaves it to the robot"):
        ImpedanceController(
            PinocchioDynamics(build_pinocchio(skill.tool), includes_gravity=True),
            skill.primitives[0].gains,
            compensate_gravity=False,
        )
