"""The force/impedance law: ρ_frc (eq. 16), output limits, finite differences, singularities."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tactile_dsl.compiler import load_skill
from tactile_dsl.control.impedance import ControllerInput, ImpedanceController, shaping
from tactile_dsl.panda_limits import Q_MAX_RAD, Q_MIN_RAD, TAU_MAX_NM
from tactile_dsl.robot.panda import build_pinocchio
from tactile_dsl.sim.table import READY_POSE

SKILL = load_skill("skills/unscrew.yaml")
ROBOT = build_pinocchio(SKILL.tool)
GAINS = SKILL.primitive("turn").gains


def test_shaping_takes_the_values_of_eq16_and_is_continuous() -> None:
    delta = 0.01
    assert shaping(-0.003, delta) == 1.0  # f_dᵀ x̃ > 0
    assert shaping(0.0, delta) == 1.0
    assert shaping(delta, delta) == 0.0
    assert shaping(0.02, delta) == 0.0
    for d in np.linspace(0.0, delta, 11):
        assert shaping(float(d), delta) == pytest.approx(
            0.5 * (1 - math.cos(math.pi * (d / delta - 1)))
        )
    grid = np.linspace(-0.005, 0.015, 20001)
    values = np.array([shaping(float(d), delta) for d in grid])
    assert np.abs(np.diff(values)).max() < 1e-3  # no jump anywhere, the ends included
    assert np.all(np.diff(values) <= 1e-15)  # monotone: fades out as the deviation grows


def _controller(**gains: object) -> ImpedanceController:
    return ImpedanceController(build_pinocchio(SKILL.tool), dataclasses.replace(GAINS, **gains))


def _fk(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pin.forwardKinematics(ROBOT.model, ROBOT.data, q)
    pin.updateFramePlacement(ROBOT.model, ROBOT.data, ROBOT.tip_frame)
    o = ROBOT.data.oMf[ROBOT.tip_frame]
    return o.translation.copy(), o.rotation.copy()


def test_impedance_torque_is_the_gradient_of_the_spring_potential() -> None:
    """Jᵀ K x̃ = −∂V/∂q for V = ½ x̃ᵀ K x̃ (translation), by central differences in q."""
    ctl = _controller(nullspace_stiffness=1e-9)
    q = READY_POSE + np.array([0.1, 0.05, -0.1, 0.1, 0.05, -0.05, 0.2])
    x, rot = _fk(q)
    inp = ControllerInput()
    inp.q[:] = q
    inp.q_posture[:] = q
    inp.x_d[:] = x + np.array([0.004, -0.003, 0.005])
    inp.R_d[:] = rot
    ctl._k_ns = 0.0
    tau = ctl.step(inp).copy() - pin.computeGeneralizedGravity(ROBOT.model, ROBOT.data, q)
    k = np.asarray(GAINS.stiffness[:3])

    def potential(qq: np.ndarray) -> float:
        xx, rr = _fk(qq)
        e = inp.x_d - xx
        er = pin.log3(inp.R_d @ rr.T)
        return 0.5 * float(e @ (k * e)) + 0.5 * float(er @ (np.asarray(GAINS.stiffness[3:]) * er))

    h = 1e-6
    grad = np.array(
        [
            (potential(q + h * np.eye(7)[i]) - potential(q - h * np.eye(7)[i])) / (2 * h)
            for i in range(7)
        ]
    )
    np.testing.assert_allclose(tau, -grad, atol=1e-6)


def test_jacobian_and_its_time_derivative_match_finite_differences() -> None:
    q = READY_POSE + 0.1
    dq = np.array([0.3, -0.2, 0.1, 0.4, -0.3, 0.2, 0.5])
    pin.computeJointJacobians(ROBOT.model, ROBOT.data, q)
    J = pin.getFrameJacobian(ROBOT.model, ROBOT.data, ROBOT.tip_frame, pin.LOCAL_WORLD_ALIGNED)
    h = 1e-7
    x_p, r_p = _fk(q + h * dq)
    x_m, r_m = _fk(q - h * dq)
    np.testing.assert_allclose(J[:3] @ dq, (x_p - x_m) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(J[3:] @ dq, pin.log3(r_p @ r_m.T) / (2 * h), atol=1e-6)
    # the controller's backward difference of J over 1 ms against pinocchio's J̇ q̇
    ctl = _controller()
    inp = ControllerInput()
    inp.q[:], inp.dq[:], inp.q_posture[:] = q - 1e-3 * dq, dq, q
    ctl.step(inp)
    inp.q[:] = q
    ctl.step(inp)
    pin.forwardKinematics(ROBOT.model, ROBOT.data, q, dq, np.zeros(7))
    acc = pin.getFrameClassicalAcceleration(
        ROBOT.model, ROBOT.data, ROBOT.tip_frame, pin.LOCAL_WORLD_ALIGNED
    )
    np.testing.assert_allclose(ctl._Jdqd[:3], acc.linear, atol=2e-3)
    np.testing.assert_allclose(ctl._Jdqd[3:], acc.angular, atol=2e-3)


def test_singular_configuration_gives_finite_torques() -> None:
    ctl = _controller()
    inp = ControllerInput()
    inp.q[:] = [0.0, 0.0, 0.0, -0.0698, 0.0, 0.0, 0.0]  # arm stretched upwards: singular
    inp.x_d[:] = [0.3, 0.2, 0.5]
    inp.f_d[:3] = [0.0, 0.0, -5.0]
    for _ in range(50):
        tau = ctl.step(inp)
        assert np.all(np.isfinite(tau))
    assert ctl.counters.nonfinite_steps == 0


def test_non_finite_input_holds_the_previous_command() -> None:
    ctl = _controller()
    inp = ControllerInput()
    inp.q[:] = READY_POSE
    inp.q_posture[:] = READY_POSE
    x, rot = _fk(READY_POSE)
    inp.x_d[:], inp.R_d[:] = x, rot
    before = ctl.step(inp).copy()
    inp.f_ext[2] = math.nan
    inp.f_d[2] = -5.0
    after = ctl.step(inp)
    np.testing.assert_array_equal(after, before)
    assert ctl.counters.nonfinite_steps == 1


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None)
@given(
    q=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7),
    dq=st.lists(st.floats(-2.0, 2.0), min_size=7, max_size=7),
    dx=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
    fd=st.lists(st.floats(-30.0, 30.0), min_size=6, max_size=6),
    fext=st.lists(st.floats(-50.0, 50.0), min_size=6, max_size=6),
    k=st.floats(10.0, 5000.0),
    kr=st.floats(1.0, 300.0),
    kp=st.floats(0.0, 5.0),
    ki=st.floats(0.0, 50.0),
    tau0=st.lists(st.floats(-100.0, 100.0), min_size=7, max_size=7),
)
def test_output_torque_respects_both_limits_for_any_state_and_gains(
    q: list[float],
    dq: list[float],
    dx: list[float],
    fd: list[float],
    fext: list[float],
    k: float,
    kr: float,
    kp: float,
    ki: float,
    tau0: list[float],
) -> None:
    gains = dataclasses.replace(GAINS, stiffness=np.array([k, k, k, kr, kr, kr]), kp=kp, ki=ki)
    ctl = ImpedanceController(ROBOT, gains)
    tau_max = np.array(TAU_MAX_NM)
    prev = np.clip(np.array(tau0), -tau_max, tau_max)
    ctl.reset(prev)
    inp = ControllerInput()
    lo, hi = np.array(Q_MIN_RAD), np.array(Q_MAX_RAD)
    inp.q[:] = lo + np.array(q) * (hi - lo)
    inp.dq[:] = dq
    inp.q_posture[:] = READY_POSE
    x, rot = _fk(inp.q)
    inp.x_d[:] = x + np.array(dx)
    inp.R_d[:] = rot
    inp.f_d[:] = fd
    inp.f_ext[:] = fext
    for _ in range(4):
        tau = ctl.step(inp)
        assert np.all(np.abs(tau) <= tau_max + 1e-12)
        assert np.all(np.abs(tau - prev) <= 1.0 + 1e-12)
        prev = tau.copy()
        inp.dq[:] *= 0.5
