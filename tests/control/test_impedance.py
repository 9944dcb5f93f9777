"""The force/impedance law: ρ_frc (eq. 16), output limits, finite differences, singularities."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tactile_dsl.control.impedance import ControllerInput, ImpedanceController, shaping
from tactile_dsl.language.compiler import load_skill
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
    ctl = _controller(nullspace_stiffness=0.0)
    q = READY_POSE + np.array([0.1, 0.05, -0.1, 0.1, 0.05, -0.05, 0.2])
    x, rot = _fk(q)
    inp = ControllerInput()
    inp.q[:] = q
    inp.q_posture[:] = q
    inp.x_d[:] = x + np.array([0.004, -0.003, 0.005])
    inp.R_d[:] = rot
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
    # the controller's J̇ q̇ against a central difference of J along q̇
    ctl = _controller()
    inp = ControllerInput()
    inp.q[:], inp.dq[:], inp.q_posture[:] = q - 1e-3 * dq, dq, q
    ctl.step(inp)  # one step earlier, along q̇: the backward difference's history
    inp.q[:] = q
    ctl.step(inp)

    def jac(qq: np.ndarray) -> np.ndarray:
        pin.computeJointJacobians(ROBOT.model, ROBOT.data, qq)
        pin.updateFramePlacements(ROBOT.model, ROBOT.data)
        return pin.getFrameJacobian(
            ROBOT.model, ROBOT.data, ROBOT.tip_frame, pin.LOCAL_WORLD_ALIGNED
        )

    jdot_dq = (jac(q + h * dq) - jac(q - h * dq)) / (2 * h) @ dq
    # O(dt) from the backward step
    np.testing.assert_allclose(ctl.terms.jdot_dq, jdot_dq, atol=2e-3)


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


def _at_rest(**gains: object) -> tuple[ImpedanceController, ControllerInput]:
    ctl = _controller(**gains)
    inp = ControllerInput()
    inp.q[:] = READY_POSE
    inp.q_posture[:] = READY_POSE
    x, rot = _fk(READY_POSE)
    inp.x_d[:], inp.R_d[:] = x, rot
    return ctl, inp


def test_rho_fades_only_beyond_the_desired_pose_along_the_force() -> None:
    ctl, inp = _at_rest(delta_frc=0.01)
    inp.f_d[2] = -5.0  # pressing down
    x, _ = _fk(READY_POSE)
    inp.x_d[:] = x + [0, 0, -0.003]  # x_d inside the surface: the tool is held back, ρ = 1
    ctl.step(inp)
    assert ctl.state.rho == 1.0
    inp.x_d[:] = x + [0, 0, 0.005]  # the tool is 5 mm beyond x_d along f_d: fading
    ctl.step(inp)
    assert ctl.state.rho == pytest.approx(shaping(0.005, 0.01), abs=1e-6)
    assert 0.0 < ctl.state.rho < 1.0


def test_integral_is_clamped_and_frozen_while_fading() -> None:
    ctl, inp = _at_rest(ki=100.0, integral_limit=2.0)
    inp.f_d[2] = -5.0
    for _ in range(200):  # 5 N missing for 0.2 s: k_i ∫ = 100 N without the clamp
        ctl.step(inp)
    assert ctl.memory().integral == pytest.approx(2.0)
    x, _ = _fk(READY_POSE)
    inp.x_d[:] = x + [0, 0, 0.009]  # far beyond x_d: ρ < ½, the integral must not move
    ctl.reset_force_integral()
    for _ in range(50):
        ctl.step(inp)
    assert ctl.state.rho < 0.5 and ctl.memory().integral == 0.0


def test_force_derivative_damps_a_rising_measurement_without_a_kick() -> None:
    ctl, inp = _at_rest(kd=0.01, kp=0.0, ki=0.0)
    inp.f_d[2] = -5.0
    inp.f_ext[2] = -5.0
    first = ctl.step(inp).copy()
    assert np.all(np.isfinite(first))
    base = ctl.terms.wrench.copy()
    np.testing.assert_allclose(base[2], ctl.terms.wrench[2])
    # f_d on from zero: the first step has no derivative kick (the filter starts at the sample)
    ctl2, inp2 = _at_rest(kd=0.01, kp=0.0, ki=0.0)
    inp2.f_d[2] = -5.0
    ctl2.step(inp2)
    assert abs(ctl2.terms.wrench[2] + 5.0 * ctl2.state.rho) < 1.0
    # the measured force rising along f_d lowers the command (derivative on the measurement)
    inp2.f_ext[2] = -2.0
    ctl2.step(inp2)
    inp2.f_ext[2] = -4.0
    f_before = ctl2.terms.wrench[2]
    ctl2.step(inp2)
    assert ctl2.terms.wrench[2] > f_before  # less push down (f along −z grows less negative)


def test_gravity_is_left_out_for_hardware() -> None:
    sim, inp = _at_rest()
    hw = ImpedanceController(build_pinocchio(SKILL.tool), GAINS, compensate_gravity=False)
    sim.reset(np.zeros(7))
    hw.reset(np.zeros(7))
    sim.max_torque_step = hw.max_torque_step = 1e9  # compare the laws, not the rate limit
    a, b = sim.step(inp).copy(), hw.step(inp).copy()
    g = pin.computeGeneralizedGravity(ROBOT.model, ROBOT.data, READY_POSE)
    np.testing.assert_allclose(a - b, g, atol=1e-9)


def test_first_hardware_command_is_rate_limited_from_zero() -> None:
    hw = ImpedanceController(build_pinocchio(SKILL.tool), GAINS, compensate_gravity=False)
    _, inp = _at_rest()
    x, _ = _fk(READY_POSE)
    inp.x_d[:] = x + [0.05, 0, 0]
    tau = hw.step(inp)
    assert np.abs(tau).max() <= 1.0 + 1e-12


def test_desired_torque_is_fed_forward() -> None:
    ctl, inp = _at_rest()
    ctl.reset(np.zeros(7))
    ctl.max_torque_step = 1e9
    base = ctl.step(inp).copy()
    inp.f_d[5] = 0.5  # 0.5 Nm about z
    with_torque = ctl.step(inp).copy()
    pin.computeJointJacobians(ROBOT.model, ROBOT.data, READY_POSE)
    J = pin.getFrameJacobian(ROBOT.model, ROBOT.data, ROBOT.tip_frame, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(with_torque - base, J.T @ [0, 0, 0, 0, 0, 0.5], atol=1e-6)


def test_one_bad_sensor_sample_does_not_poison_the_controller() -> None:
    ctl, inp = _at_rest()
    inp.f_d[2] = -5.0
    ctl.step(inp)
    inp.f_ext[2] = math.nan
    ctl.step(inp)
    inp.f_ext[2] = 0.0
    for _ in range(20):
        tau = ctl.step(inp)
    assert np.all(np.isfinite(tau)) and math.isfinite(ctl.memory().integral)
    assert ctl.counters.nonfinite_steps == 1 and ctl.consecutive_nonfinite == 0


def _drive_out_of_reach(monkeypatch: pytest.MonkeyPatch | None) -> tuple[np.ndarray, int]:
    import mujoco

    import tactile_dsl.control.impedance as impedance
    from tactile_dsl.robot.panda import mujoco_panda_spec

    if monkeypatch is not None:  # the law without the fade, as a control experiment
        monkeypatch.setattr(impedance, "LAMBDA_MAX_TRANSLATION", 1e12)
        monkeypatch.setattr(impedance, "LAMBDA_MAX_ROTATION", 1e12)
    m = mujoco_panda_spec(SKILL.tool).compile()
    d = mujoco.MjData(m)
    d.qpos[:7] = READY_POSE
    mujoco.mj_forward(m, d)
    ctl, inp = _at_rest()
    ctl.reset(d.qfrc_bias[:7].copy())
    x0, _ = _fk(READY_POSE)
    swing = np.zeros(7)
    for k in range(2000):
        inp.q[:], inp.dq[:] = d.qpos[:7], d.qvel[:7]
        inp.x_d[:] = x0 + min(1.0, k / 1000) * np.array([0.6, 0.0, 0.4])  # out of reach
        d.ctrl[:] = ctl.step(inp)
        mujoco.mj_step(m, d)
        swing = np.maximum(swing, np.abs(d.qpos[:7] - READY_POSE))
    return swing, ctl.counters.torque_clipped_steps


def test_driving_into_the_elbow_singularity_does_not_flail(monkeypatch: pytest.MonkeyPatch) -> None:
    """Dragging the tip out of reach stretches the elbow, where the apparent mass Λ grows
    without bound; the faded inertial feed-forward keeps Λ J̇ q̇ from dominating the command."""
    swing, clipped = _drive_out_of_reach(None)
    assert swing[0] < 0.2 and swing[2] < 0.2, (
        f"joints 1 and 3 swung {swing[0]:.2f}, {swing[2]:.2f} rad"
    )
    assert clipped < 300
    swing_raw, clipped_raw = _drive_out_of_reach(monkeypatch)
    assert max(swing_raw[0], swing_raw[2]) > 1.0 and clipped_raw > clipped  # the defect, shown


def test_restored_memory_repeats_the_same_commands() -> None:
    """memory()/restore() put back everything a step carries to the next: from the same inputs
    the restored controller commands exactly what it did (force integral, filter, J history
    and the rate limit's last command included)."""
    ctl, inp = _at_rest(kp=0.5, ki=5.0, kd=0.01)
    inp.f_d[2] = -5.0
    inp.f_ext[2] = -3.0
    inp.dq[:] = 0.05
    for _ in range(20):
        ctl.step(inp)
    saved = ctl.memory()
    first = [ctl.step(inp).copy() for _ in range(10)]
    assert abs(ctl.memory().integral - saved.integral) > 1e-3  # the integral moved on
    ctl.restore(saved)
    again = [ctl.step(inp).copy() for _ in range(10)]
    np.testing.assert_array_equal(np.array(first), np.array(again))


def test_damping_is_critical_along_every_principal_direction_of_lambda() -> None:
    """With isotropic K (k I), D Λ⁻¹ has eigenvalues 2ζ√(k/λ_i): every principal direction of Λ
    critically damped, the light turn of a tilted tool included, and dt·D Λ⁻¹ well inside the
    1 kHz loop's stability bound of 2 (damping axis by axis with Λ_ii reached 2.7 here)."""
    k = 400.0
    ctl, inp = _at_rest(stiffness=(k,) * 6, damping_ratio=1.0)
    tilted = READY_POSE + np.array([0.0, 0.0, 0.0, 0.0, 0.0, -0.785, 0.0])  # tool 45° off vertical
    inp.q[:] = inp.q_posture[:] = tilted
    inp.x_d[:], inp.R_d[:] = _fk(tilted)
    ctl.step(inp)
    lam = ctl.terms.lam.copy()
    damping = ctl.terms.damping.copy()
    np.testing.assert_allclose(damping, damping.T, atol=1e-9)
    lam_eig = np.linalg.eigvalsh(lam)
    rates = np.sort(np.linalg.eigvals(damping @ np.linalg.inv(lam)).real)
    np.testing.assert_allclose(rates, np.sort(2.0 * np.sqrt(k / lam_eig)), rtol=1e-6)
    assert lam_eig.min() < 0.02  # the light direction is there, and not along a world axis
    assert np.all(np.abs(np.diag(lam)) > 5 * lam_eig.min())
    assert rates.max() * 1e-3 < 1.0
