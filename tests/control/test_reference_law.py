"""The optimised force/impedance law against the plain reference of eqs. (10)-(16), on random
states of the Panda model holding the unscrew skill's tool.

Agreement is asked to 1e-9 of the torque's norm (plus 1e-9 Nm, for a command near zero): the two
compute Λ differently (an Eigen Cholesky solve and the eigen-decomposition of Λ⁻¹, against
explicit inverses), which the conditioning of J M⁻¹ Jᵀ + εI (at most about 1e4 here) turns into
relative differences of about 1e-12.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from tactile_dsl.compiled import ControllerGains
from tactile_dsl.control.impedance import ControllerInput, ImpedanceController
from tactile_dsl.language.compiler import load_skill
from tactile_dsl.panda_limits import Q_MAX_RAD, Q_MIN_RAD
from tactile_dsl.robot.panda import build_pinocchio
from tactile_dsl.sim.table import READY_POSE

from ..conftest import ROOT
from .reference_law import ReferenceLaw

SKILL = load_skill(ROOT / "skills" / "unscrew.yaml")
GAINS = SKILL.primitive("turn").gains
RELATIVE = 1e-9
N_STATES = 240
DT = 1e-3


def _close(a: np.ndarray, b: np.ndarray) -> None:
    scale = RELATIVE * max(float(np.linalg.norm(b)), 1.0)
    assert float(np.linalg.norm(a - b)) <= scale, (a, b, np.linalg.norm(a - b) / scale)


def _tip(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    robot = build_pinocchio(SKILL.tool)
    pin.forwardKinematics(robot.model, robot.data, q)
    pin.updateFramePlacements(robot.model, robot.data)
    o = robot.data.oMf[robot.tip_frame]
    return o.translation.copy(), o.rotation.copy()


def _random_gains(rng: np.random.Generator) -> ControllerGains:
    k, kr = rng.uniform(100.0, 3000.0, 3), rng.uniform(5.0, 300.0, 3)
    fixed = rng.random() < 0.3
    return dataclasses.replace(
        GAINS,
        stiffness=np.concatenate([k, kr]),
        damping_ratio=None if fixed else float(rng.uniform(0.5, 1.5)),
        damping=np.concatenate([rng.uniform(5, 80, 3), rng.uniform(0.5, 5, 3)]) if fixed else None,
        nullspace_stiffness=float(rng.uniform(0.0, 20.0)),
        kp=float(rng.uniform(0.0, 2.0)),
        ki=float(rng.uniform(0.0, 50.0)),
        kd=float(rng.uniform(0.0, 0.02)),
        integral_limit=float(rng.uniform(0.5, 10.0)),
        delta_frc=float(rng.uniform(0.002, 0.02)),
    )


def _random_input(rng: np.random.Generator, in_contact: bool) -> ControllerInput:
    lo, hi = np.array(Q_MIN_RAD) + 0.1, np.array(Q_MAX_RAD) - 0.1
    inp = ControllerInput()
    inp.q[:] = rng.uniform(lo, hi)
    inp.dq[:] = rng.uniform(-1.0, 1.0, 7)
    x, R = _tip(inp.q)
    inp.x_d[:] = x + rng.uniform(-0.02, 0.02, 3)
    inp.R_d[:] = pin.exp3(rng.uniform(-0.3, 0.3, 3)) @ R
    inp.v_d[:] = rng.uniform(-0.1, 0.1, 6)
    inp.a_d[:] = rng.uniform(-0.5, 0.5, 6)
    inp.q_posture[:] = READY_POSE + rng.uniform(-0.3, 0.3, 7)
    inp.feedforward = bool(rng.random() < 0.7)
    if in_contact:
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        inp.f_d[:3] = rng.uniform(1.0, 15.0) * n
        if rng.random() < 0.5:
            inp.f_d[3:] = rng.uniform(-0.5, 0.5, 3)
        # the tool behind x_d, within δ_frc beyond it (ρ fading), or past it
        inp.x_d[:] = x - rng.uniform(-0.01, 0.03) * n
        inp.f_ext[:] = np.concatenate(
            [inp.f_d[:3] * rng.uniform(0.0, 1.5) + rng.normal(0, 0.5, 3), rng.normal(0, 0.1, 3)]
        )
    elif rng.random() < 0.3:
        inp.f_d[3:] = rng.uniform(-0.5, 0.5, 3)  # a desired torque alone
    return inp


def _pair(
    gains: ControllerGains, gravity: bool, **limits: float
) -> tuple[ImpedanceController, ReferenceLaw]:
    ctl = ImpedanceController(
        build_pinocchio(SKILL.tool),
        gains,
        compensate_gravity=gravity,
        **({"tau_max": (limits["tau_max"],) * 7} if "tau_max" in limits else {}),
        **({"max_torque_step": limits["step"]} if "step" in limits else {}),
    )
    ref = ReferenceLaw(build_pinocchio(SKILL.tool), gains, compensate_gravity=gravity)
    ref.tau_max = ctl.tau_max.copy()
    ref.max_torque_step = ctl.max_torque_step
    return ctl, ref


@pytest.mark.parametrize("seed", range(4))
def test_law_agrees_with_the_reference_on_random_states(seed: int) -> None:
    """Unlimited torques, so that the law itself is compared: two steps per state (the first
    one step back along q̇, giving J̇ q̇ its history), in and out of contact."""
    rng = np.random.default_rng(seed)
    kinds = {"contact": 0, "free": 0, "no feed-forward": 0, "fixed damping": 0, "rho<1": 0}
    for i in range(N_STATES // 4):
        gains = _random_gains(rng)
        in_contact = i % 2 == 0
        inp = _random_input(rng, in_contact)
        ctl, ref = _pair(gains, gravity=bool(i % 3), tau_max=1e9, step=math.inf)
        q = inp.q.copy()
        inp.q[:] = q - DT * inp.dq
        _close(ctl.step(inp), ref.step(inp))
        inp.q[:] = q
        tau, tau_ref = ctl.step(inp).copy(), ref.step(inp)
        _close(tau, tau_ref)
        assert ctl.state.rho == pytest.approx(ref.rho, rel=1e-12, abs=1e-12)
        assert ctl.state.force_error == pytest.approx(ref.force_error, rel=1e-12, abs=1e-12)
        assert ctl.memory().integral == pytest.approx(ref.integral, rel=1e-12, abs=1e-15)
        kinds["contact" if in_contact else "free"] += 1
        kinds["no feed-forward"] += not inp.feedforward
        kinds["fixed damping"] += gains.damping is not None
        kinds["rho<1"] += ref.rho < 1.0
    assert all(v >= 3 for v in kinds.values()), kinds


def test_law_agrees_with_the_reference_over_a_sequence_with_its_limits() -> None:
    """600 steps with the Panda's limits: a press whose measured force lags (the integral
    winds up to its clamp), a contact loss with the tool moving on beyond x_d (ρ fades, the
    integral freezes), a bad sensor sample, a gain switch and stiffness steps that the torque
    and torque-rate limits cut."""
    rng = np.random.default_rng(11)
    gains = dataclasses.replace(GAINS, ki=80.0, integral_limit=3.0, kd=0.01)
    ctl, ref = _pair(gains, gravity=True)
    inp = ControllerInput()
    x0, R_0 = _tip(READY_POSE)
    inp.q_posture[:] = READY_POSE
    amp, omega = rng.uniform(-0.2, 0.2, 7), rng.uniform(1.0, 4.0, 7)
    rho_low = clamped = 0
    for k in range(600):
        t = k * DT
        inp.q[:] = READY_POSE + amp * np.sin(omega * t)
        inp.dq[:] = amp * omega * np.cos(omega * t)
        x, _ = _tip(inp.q)
        inp.x_d[:] = x0 + [0.0, 0.0, -0.004]
        inp.R_d[:] = R_0
        inp.f_d[:] = [0, 0, -5.0, 0, 0, 0] if 50 <= k < 450 else 0.0
        inp.f_ext[:] = 0.0
        if 50 <= k < 300:
            inp.f_ext[2] = -2.0 * min(1.0, (k - 50) / 100)  # pressing, short of f_d
        if 300 <= k < 450:
            inp.x_d[:] = x + [0.0, 0.0, 0.001 + 3e-5 * (k - 300)]  # moving on beyond x_d
        if k == 200:
            inp.f_ext[2] = math.nan
        if k == 350:
            ctl.reset_force_integral()
            ref.reset_force_integral()
        if k == 400:
            switched = dataclasses.replace(gains, stiffness=np.array([3000.0] * 3 + [200.0] * 3))
            ctl.set_gains(switched)
            ref.gains = switched
        if k == 500:  # a far target: torque-rate limit, then the torque limit
            inp.x_d[:] = x0 + [0.3, 0.2, -0.2]
        _close(ctl.step(inp).copy(), ref.step(inp))
        assert ctl.memory().integral == pytest.approx(ref.integral, rel=1e-12, abs=1e-15)
        clamped += abs(ref.integral) == gains.integral_limit
        rho_low += ref.rho <= 0.5
    c, r = ctl.counters, ref.counters
    assert (c.torque_clipped_steps, c.torque_rate_clipped_steps, c.nonfinite_steps) == (
        r.torque_clipped_steps,
        r.torque_rate_clipped_steps,
        r.nonfinite_steps,
    )
    np.testing.assert_array_equal(c.torque_clipped_per_joint, r.torque_clipped_per_joint)
    np.testing.assert_array_equal(c.torque_rate_clipped_per_joint, r.torque_rate_clipped_per_joint)
    assert c.max_torque_ratio == pytest.approx(r.max_torque_ratio, rel=1e-12)
    assert c.max_torque_step_demanded == pytest.approx(r.max_torque_step_demanded, rel=1e-9)
    # every part was exercised
    assert clamped > 10 and rho_low > 10, (clamped, rho_low)
    assert r.torque_rate_clipped_steps > 0 and r.torque_clipped_steps > 0 and r.nonfinite_steps == 1


def test_gain_switches_back_and_forth_agree_with_the_reference() -> None:
    """Each primitive's gains are worked out once (prepared before the loop) and switched to by
    a copy: switching among gains with a fixed damping and with a damping ratio, back and
    forth, steps as the reference law does with those gains."""
    rng = np.random.default_rng(5)
    ratio = dataclasses.replace(_random_gains(rng), damping_ratio=0.9, damping=None)
    fixed = dataclasses.replace(
        _random_gains(rng), damping_ratio=None, damping=np.array([40.0] * 3 + [2.0] * 3)
    )
    ctl, ref = _pair(ratio, gravity=True)
    ctl.prepare_gains(fixed)
    assert ctl.gains is ratio  # preparing does not switch
    for k, gains in enumerate([ratio, fixed, ratio, fixed, ratio] * 4):
        ctl.set_gains(gains)
        ref.gains = gains
        inp = _random_input(rng, in_contact=k % 2 == 0)
        _close(ctl.step(inp).copy(), ref.step(inp))
