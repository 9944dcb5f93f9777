"""DMPs (eqs. 3–7) and the unit-quaternion DMP: convergence, fits, scaling, SO(3) behaviour."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tactile_dsl.geometry import quat_conj, quat_exp, quat_log, quat_mul
from tactile_dsl.motion.basis import (
    DmpConstants,
    FloatArray,
    Integration,
    basis_centres,
    basis_widths,
    forcing_scale,
    minimum_jerk,
)
from tactile_dsl.motion.position_dmp import PositionDmp, unit_rollout
from tactile_dsl.motion.quaternion_dmp import QuaternionDmp

from .reference_rollout import reference_unit_rollout


def _demo(t: np.ndarray) -> np.ndarray:
    """A smooth 3-D demonstration that starts and ends at rest (a reach with a bump) [m]."""
    tau = t / t[-1]
    y, _, _ = minimum_jerk(tau)
    bump = np.sin(np.pi * tau) ** 2
    return np.stack(
        (0.10 * y, 0.04 * y + 0.02 * bump, -0.03 * y + 0.01 * np.sin(2 * np.pi * tau) * bump), 1
    )


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
    st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
    st.floats(0.3, 5.0),
)
def test_converges_to_the_goal(x0: list[float], g: list[float], duration: float) -> None:
    dmp = PositionDmp.minimum_jerk(3, duration)
    roll = dmp.rollout(np.array(x0), np.array(g), settle=1.0)
    np.testing.assert_allclose(roll.x[-1], g, atol=1e-4 + 1e-3 * np.abs(np.subtract(g, x0)).max())
    assert np.abs(roll.xd[-1]).max() < 1e-2 * max(1.0, np.abs(np.subtract(g, x0)).max())


def test_reproduces_a_demonstration() -> None:
    t = np.linspace(0.0, 2.0, 2001)
    x = _demo(t)
    dmp = PositionDmp.fit(t, x, DmpConstants(n_basis=40))
    roll = dmp.rollout(x[0], x[-1])
    rmse = float(np.sqrt(np.mean((roll.x[: len(t)] - x) ** 2)))
    assert rmse < 5e-4  # 0.5 mm on a 10 cm motion


def test_temporal_scaling_changes_duration_not_shape() -> None:
    t = np.linspace(0.0, 2.0, 2001)
    x = _demo(t)
    dmp = PositionDmp.fit(t, x)
    fast, slow = (
        dmp.rollout(x[0], x[-1]),
        PositionDmp(dmp.weights, 4.0, dmp.constants, dmp.fixed_scale).rollout(x[0], x[-1]),
    )
    assert len(slow.x) == pytest.approx(2 * len(fast.x), abs=2)
    # the same path in phase: sample the slow one at twice the time
    np.testing.assert_allclose(slow.x[::2][: len(fast.x)], fast.x, atol=2e-4)
    assert np.abs(slow.xd).max() == pytest.approx(np.abs(fast.xd).max() / 2, rel=0.02)


def test_rk4_and_euler_agree() -> None:
    dmp = PositionDmp.minimum_jerk(1, 1.5)
    a = dmp.rollout(np.zeros(1), np.ones(1), integration="euler")
    b = dmp.rollout(np.zeros(1), np.ones(1), integration="rk4")
    np.testing.assert_allclose(a.x, b.x, atol=2e-3)
    tau = np.arange(len(b.x)) * 1e-3 / 1.5
    np.testing.assert_allclose(b.x[:, 0], minimum_jerk(tau)[0], atol=2e-3)


class OnlineDmp:
    """Eqs. (3)–(7) integrated one explicit Euler step at a time, with a goal that may change on
    the way: state x [m], z = λ ẋ [m], time t [s]."""

    def __init__(self, dmp: PositionDmp, x0: FloatArray, g: FloatArray) -> None:
        self.dmp = dmp
        self.x0 = x0.copy()
        self.g = g.copy()
        self.x = x0.copy()
        self.z = np.zeros_like(x0)
        self.t = 0.0
        c = basis_centres(dmp.constants.n_basis, dmp.constants.alpha_s)
        self._c, self._d = c, basis_widths(c)

    def set_goal(self, g: FloatArray) -> None:
        self.g = np.asarray(g, float).copy()

    def step(self, dt: float) -> FloatArray:
        k, lam = self.dmp.constants, self.dmp.duration
        s = math.exp(-k.alpha_s * self.t / lam)
        psi = np.exp(-((s - self._c) ** 2) / (2.0 * self._d**2))
        scale = forcing_scale(self.g - self.x0, self.dmp.fixed_scale)
        f = (self.dmp.weights @ psi) / max(float(psi.sum()), 1e-300) * s * scale
        dz = (k.alpha_z * (k.beta_z * (self.g - self.x) - self.z) + f) / lam
        self.x = self.x + dt * self.z / lam
        self.z = self.z + dt * dz
        self.t += dt
        return self.x


def test_online_goal_change() -> None:
    dmp = PositionDmp.minimum_jerk(3, 1.0)
    state = OnlineDmp(dmp, np.zeros(3), np.array([0.1, 0.0, 0.0]))
    for _ in range(400):
        state.step(1e-3)
    state.set_goal(np.array([0.1, 0.05, 0.0]))
    for _ in range(3000):
        state.step(1e-3)
    np.testing.assert_allclose(state.x, [0.1, 0.05, 0.0], atol=1e-4)


def _angle_between(a: np.ndarray, b: np.ndarray) -> float:
    return float(2 * np.linalg.norm(quat_log(quat_mul(a, quat_conj(b)))))


@pytest.mark.parametrize("integration", ["euler", "rk4"])
def test_quaternion_dmp_stays_unit_and_goes_the_short_way(integration: str) -> None:
    q0 = np.array([1.0, 0.0, 0.0, 0.0])
    axis = np.array([1.0, 2.0, -1.0]) / math.sqrt(6)
    g = quat_exp(
        0.5 * math.radians(200.0) * axis
    )  # 200 degrees: the short way is 160 the other way
    roll = QuaternionDmp.minimum_jerk(2.0).rollout(q0, g, integration=integration)  # type: ignore[arg-type]
    assert np.abs(np.linalg.norm(roll.x, axis=1) - 1.0).max() < 1e-12
    assert _angle_between(roll.x[-1], g) < 1e-3
    travelled = max(_angle_between(q, q0) for q in roll.x)
    assert travelled == pytest.approx(math.radians(160.0), abs=math.radians(0.5))


def test_quaternion_dmp_reproduces_a_demonstration() -> None:
    t = np.linspace(0.0, 2.0, 2001)
    tau, _, _ = minimum_jerk(t / 2.0)
    r = np.stack((0.8 * tau, 0.3 * np.sin(np.pi * tau) ** 2, -0.5 * tau), 1)
    q = quat_exp(0.5 * r)
    dmp = QuaternionDmp.fit(t, q, DmpConstants(n_basis=40))
    roll = dmp.rollout(q[0], q[-1])
    err = [_angle_between(a, b) for a, b in zip(roll.x[: len(t)], q, strict=True)]
    assert max(err) < 5e-3  # rad


def test_position_and_orientation_finish_together() -> None:
    duration = 1.7
    pos = PositionDmp.minimum_jerk(3, duration).rollout(np.zeros(3), np.array([0.1, 0.0, 0.0]))
    rot = QuaternionDmp.minimum_jerk(duration).rollout(
        np.array([1.0, 0, 0, 0]), quat_exp(np.array([0.0, 0.0, 1.2]))
    )
    assert len(pos.x) == len(rot.x)
    # progress along each, in the shared phase, agrees at every instant
    p_progress = pos.x[:, 0] / 0.1
    r_progress = np.array([_angle_between(q, np.array([1.0, 0, 0, 0])) for q in rot.x]) / 2.4
    np.testing.assert_allclose(p_progress, r_progress, atol=2e-3)


def test_an_axis_that_returns_to_its_start_keeps_its_shape_continuously() -> None:
    t = np.linspace(0.0, 2.0, 2001)
    tau, _, _ = minimum_jerk(t / 2.0)
    bump = 0.02 * np.sin(np.pi * t / 2.0) ** 2
    x = np.stack((0.1 * tau, bump, np.zeros_like(t)), 1)
    dmp = PositionDmp.fit(t, x)
    assert dmp.fixed_scale is not None and np.isnan(dmp.fixed_scale[0]) and dmp.fixed_scale[1] > 0
    heights = []
    for g_y in (-0.0012, -0.0009, 0.0, 0.0009, 0.0012):  # goals either side of the start
        roll = dmp.rollout(x[0], np.array([0.1, g_y, 0.0]))
        heights.append(float(roll.x[:2001, 1].max() - max(0.0, g_y)))
    np.testing.assert_allclose(heights, 0.02, atol=2e-3)  # the 2 cm bump, whatever the goal


def test_rk4_quaternion_rollout_converges_faster_than_euler() -> None:
    rng = np.random.default_rng(5)
    w = rng.normal(0.0, 40.0, (3, 10))
    dmp = QuaternionDmp(w, 1.0, DmpConstants(n_basis=10), np.full(3, np.nan))
    q0, g = np.array([1.0, 0, 0, 0]), quat_exp(np.array([0.3, -0.2, 0.5]))
    fine = dmp.rollout(q0, g, dt=1e-4, integration="rk4").x[::100]
    coarse_rk4 = dmp.rollout(q0, g, dt=1e-2, integration="rk4").x
    coarse_euler = dmp.rollout(q0, g, dt=1e-2, integration="euler").x
    n = min(len(fine), len(coarse_rk4))
    err_rk4 = max(_angle_between(a, b) for a, b in zip(fine[:n], coarse_rk4[:n], strict=True))
    err_euler = max(_angle_between(a, b) for a, b in zip(fine[:n], coarse_euler[:n], strict=True))
    assert err_rk4 < 0.1 * err_euler


@pytest.mark.parametrize("integration", ["euler", "rk4"])
@pytest.mark.parametrize("seed", range(3))
def test_the_compiled_unit_rollout_is_the_python_one(integration: Integration, seed: int) -> None:
    """The compiled rollout (native_dmp.cpp) integrates as the plain Python transcription
    does, to 1e-12 of the motion's scale: random weights of several axes (and the identity's,
    as the rollout fit asks for), durations and basis sizes."""
    rng = np.random.default_rng(seed)
    n_basis = int(rng.integers(5, 40))
    constants = DmpConstants(n_basis, alpha_z=25.0, beta_z=6.25, alpha_s=float(rng.uniform(2, 6)))
    weights = rng.normal(0.0, 300.0, (3, n_basis)) if seed else np.eye(n_basis)
    duration, dt = float(rng.uniform(0.3, 4.0)), 1e-3
    u = unit_rollout(weights, duration, constants, dt, integration, settle=0.5)
    ys, zs = reference_unit_rollout(weights, duration, constants, dt, integration, 0.5)
    got_y = np.hstack((u.y, u.a))
    got_z = np.hstack((u.yd, u.ad)) * duration
    scale = max(1.0, float(np.abs(ys).max()))
    np.testing.assert_allclose(got_y, ys, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(got_z, zs, rtol=0, atol=1e-12 * max(1.0, float(np.abs(zs).max())))
    assert u.y.shape == (round(duration * 1.5 / dt) + 1, weights.shape[0])
