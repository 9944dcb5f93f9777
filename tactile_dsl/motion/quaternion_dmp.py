"""Ude et al.'s (2014) unit-quaternion DMP, on the phase shared with the position DMP:

    λ η̇ = α_z (β_z 2 log(g ∗ q̄) − η) + D_o Σ ω_i ψ_i / Σ ψ_i · s,   λ q̇ = ½ η ∗ q,

with D_o = diag(2 log(g ∗ q̄0)) (or the fit's fixed scales, :mod:`tactile_dsl.motion.basis`),
η = λ ω and ω the angular velocity [rad/s] in the frame the quaternions are expressed in. It
lives on SO(3): unit norm is kept and the error goes the short way round. Position and
orientation share s, so they never drift apart and finish together.

:class:`QuaternionIntegration` integrates a rollout a chunk of rows at a time, so a rollout whose
goal is known only when a primitive starts can be spread over many control periods.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import Quat, Vec3, quat_conj, quat_log, quat_mul, quat_turn, rotation_error
from ..panda_limits import CONTROL_PERIOD_S
from .basis import (
    DEFAULT_CONSTANTS,
    DmpConstants,
    DmpRollout,
    FloatArray,
    Integration,
    forcing_features,
    forcing_scale,
)
from .fit import fit_quaternion_weights, minimum_jerk_weights

__all__ = ["QuaternionDmp", "QuaternionIntegration"]


class QuaternionDmp:
    """A unit-quaternion DMP: ``weights`` (3, N), ``duration`` λ > 0 [s], ``fixed_scale`` (3,)
    from a fit (NaN: Ude's D_o) or None."""

    def __init__(
        self,
        weights: FloatArray,
        duration: float,
        constants: DmpConstants = DEFAULT_CONSTANTS,
        fixed_scale: FloatArray | None = None,
    ) -> None:
        w = np.asarray(weights, float)
        if w.shape != (3, constants.n_basis):
            raise ValueError(f"weights must be (3, {constants.n_basis}), got {w.shape}")
        if duration <= 0:
            raise ValueError("duration must be positive")
        self.weights = w
        self.duration = duration
        self.constants = constants
        self.fixed_scale = fixed_scale

    @classmethod
    def fit(
        cls, t: FloatArray, q: FloatArray, constants: DmpConstants = DEFAULT_CONSTANTS
    ) -> QuaternionDmp:
        """Least-squares fit to unit quaternions q (T, 4) at times t (T,) [s]."""
        w, lam, fixed = fit_quaternion_weights(t, q, constants)
        return cls(w, lam, constants, fixed)

    @classmethod
    def minimum_jerk(
        cls, duration: float, constants: DmpConstants = DEFAULT_CONSTANTS
    ) -> QuaternionDmp:
        """The minimum-jerk profile on every axis: the geodesic from q0 to g."""
        return cls(np.tile(minimum_jerk_weights(constants), (3, 1)), duration, constants)

    def rollout(
        self,
        q0: FloatArray,
        g: FloatArray,
        dt: float = CONTROL_PERIOD_S,
        integration: Integration = "euler",
        settle: float = 0.5,
    ) -> DmpRollout:
        """Integrate from q0 to g (4,): Euler as in the seed, or RK4 on the Lie algebra (the
        stages' angular velocities combined as in RK4, each applied through the exponential
        map)."""
        run = QuaternionIntegration(self, dt, integration, settle)
        run.reset(q0, g)
        run.advance(run.n)
        return DmpRollout(dt, run.x.copy(), run.xd.copy(), run.xdd.copy())


class QuaternionIntegration:
    """A :class:`QuaternionDmp`'s rollout integrated a chunk of rows at a time into buffers
    allocated once (:class:`~tactile_dsl.motion.trajectory.PrimitiveMotion` fills them while
    the primitive runs).

    Row i of ``x`` (n, 4) (unit quaternions), ``xd`` (n, 3) (angular velocity [rad/s]) and
    ``xdd`` (n, 3) (angular acceleration [rad/s²], central differences of ``xd`` as
    :func:`numpy.gradient`) is time i·dt; n = round(λ (1 + settle) / dt) + 1. Rows
    [0, ``ready``) are final; :meth:`advance` integrates more. The result does not depend on
    how the rows are chunked.
    """

    def __init__(
        self, dmp: QuaternionDmp, dt: float, integration: Integration, settle: float
    ) -> None:
        self.dmp = dmp
        self.dt = dt
        self.integration: Integration = integration
        self.n = round(dmp.duration * (1.0 + settle) / dt) + 1
        self.x = np.zeros((self.n, 4))
        self.xd = np.zeros((self.n, 3))
        self.xdd = np.zeros((self.n, 3))
        self._g: Quat = (1.0, 0.0, 0.0, 0.0)
        self._scale = np.ones(3)
        self._q: Quat = (1.0, 0.0, 0.0, 0.0)
        self._eta: Vec3 = (0.0, 0.0, 0.0)
        self.rows = 0  # rows of x and xd integrated
        self.ready = 0  # rows of x, xd and xdd final

    def reset(self, q0: FloatArray, g: FloatArray) -> None:
        """Start a rollout from q0 to g (4,, normalised here); no rows integrated yet."""
        q0 = np.asarray(q0, float) / np.linalg.norm(q0)
        g = np.asarray(g, float) / np.linalg.norm(g)
        self._scale = forcing_scale(
            2.0 * quat_log(quat_mul(g, quat_conj(q0))), self.dmp.fixed_scale
        )
        qw, qx, qy, qz = (float(v) for v in q0)
        gw, gx, gy, gz = (float(v) for v in g)
        self._q, self._g = (qw, qx, qy, qz), (gw, gx, gy, gz)
        self._eta = (0.0, 0.0, 0.0)
        self.rows = self.ready = 0

    def advance(self, rows: int) -> int:
        """Integrate up to ``rows`` more rows; returns the number of final rows."""
        a = self.rows
        b = min(self.n, a + rows)
        if b > a:
            if self.integration == "euler":
                self._euler(a, b)
            else:
                self._rk4(a, b)
            self.rows = b
            self._differentiate()
        return self.ready

    def until(self, ready: int) -> None:
        """Integrate until at least min(``ready``, n) rows are final."""
        while self.ready < min(ready, self.n):
            self.advance(max(ready - self.rows + 1, 1))

    def _differentiate(self) -> None:
        """xdd for the rows whose neighbours are known (np.gradient's formulas, first order at
        the ends)."""
        a, n, dt = self.ready, self.n, self.dt
        b = n if self.rows == n else max(self.rows - 1, 0)
        if b <= a:
            return
        xd, xdd = self.xd, self.xdd
        lo = max(a, 1)
        hi = min(b, n - 1)
        if hi > lo:
            np.subtract(xd[lo + 1 : hi + 1], xd[lo - 1 : hi - 1], out=xdd[lo:hi])
            xdd[lo:hi] *= 0.5 / dt
        if a == 0 and n > 1:
            xdd[0] = (xd[1] - xd[0]) / dt
        if b == n and n > 1:
            xdd[n - 1] = (xd[n - 1] - xd[n - 2]) / dt
        self.ready = b

    def _euler(self, a: int, b: int) -> None:
        """Explicit Euler for rows [a, b): the chunk's forcing terms at once (they depend on the
        phase only), each step's quaternion algebra in float tuples (per-row kernels of
        :mod:`tactile_dsl.geometry`)."""
        k, lam, dt = self.dmp.constants, self.dmp.duration, self.dt
        s = np.exp(-k.alpha_s * np.arange(a, b) * dt / lam)
        forcing = (forcing_features(s, k) @ self.dmp.weights.T) * self._scale  # (b - a, 3)
        az, bz = k.alpha_z, k.beta_z
        g, q = self._g, self._q
        e0, e1, e2 = self._eta  # η
        inv_lam, h = 1.0 / lam, 0.5 * dt / lam
        out_q: list[Quat] = []
        out_w: list[Vec3] = []
        for fx, fy, fz in forcing.tolist():
            out_q.append(q)
            out_w.append((e0 * inv_lam, e1 * inv_lam, e2 * inv_lam))
            r0, r1, r2 = rotation_error(g, q)
            d0 = (az * (bz * r0 - e0) + fx) * inv_lam
            d1 = (az * (bz * r1 - e1) + fy) * inv_lam
            d2 = (az * (bz * r2 - e2) + fz) * inv_lam
            q = quat_turn(q, h, (e0, e1, e2))  # q ← exp(dt η / (2 λ)) ∗ q
            norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
            q = (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)
            e0, e1, e2 = e0 + dt * d0, e1 + dt * d1, e2 + dt * d2
        self.x[a:b] = out_q
        self.xd[a:b] = out_w
        self._q, self._eta = q, (e0, e1, e2)

    def _rk4(self, a: int, b: int) -> None:
        """RK4 on the Lie algebra for rows [a, b): the stages' angular velocities combined as in
        RK4, each applied through the exponential map; the forcing of each stage's phase for the
        chunk at once, the rest in float tuples as in :meth:`_euler`."""
        k, lam, dt = self.dmp.constants, self.dmp.duration, self.dt
        rows = np.arange(a, b)
        s = np.exp(-k.alpha_s * rows * dt / lam)
        half = math.exp(-k.alpha_s * 0.5 * dt / lam)
        phases = np.concatenate((s, s * half, s * (half * half)))
        f = (forcing_features(phases, k) @ self.dmp.weights.T) * self._scale
        n = b - a
        f1, f2, f4 = f[:n].tolist(), f[n : 2 * n].tolist(), f[2 * n :].tolist()
        az, bz, inv_lam = k.alpha_z, k.beta_z, 1.0 / lam
        g = self._g
        q = self._q
        e = self._eta
        out_q: list[Quat] = []
        out_w: list[Vec3] = []

        def deta(q_: Quat, e_: Vec3, fs: list[float]) -> Vec3:
            r0, r1, r2 = rotation_error(g, q_)
            return (
                (az * (bz * r0 - e_[0]) + fs[0]) * inv_lam,
                (az * (bz * r1 - e_[1]) + fs[1]) * inv_lam,
                (az * (bz * r2 - e_[2]) + fs[2]) * inv_lam,
            )

        for i in range(n):
            out_q.append(q)
            out_w.append((e[0] * inv_lam, e[1] * inv_lam, e[2] * inv_lam))
            # stage angular velocities w_j = η_j / λ; q_j = exp(c dt w / 2) ∗ q
            d1 = deta(q, e, f1[i])
            e2 = (e[0] + 0.5 * dt * d1[0], e[1] + 0.5 * dt * d1[1], e[2] + 0.5 * dt * d1[2])
            q2 = quat_turn(q, 0.25 * dt * inv_lam, e)
            d2 = deta(q2, e2, f2[i])
            e3 = (e[0] + 0.5 * dt * d2[0], e[1] + 0.5 * dt * d2[1], e[2] + 0.5 * dt * d2[2])
            q3 = quat_turn(q, 0.25 * dt * inv_lam, e2)
            d3 = deta(q3, e3, f2[i])
            e4 = (e[0] + dt * d3[0], e[1] + dt * d3[1], e[2] + dt * d3[2])
            q4 = quat_turn(q, 0.5 * dt * inv_lam, e3)
            d4 = deta(q4, e4, f4[i])
            mean = (
                (e[0] + 2.0 * e2[0] + 2.0 * e3[0] + e4[0]) / 6.0,
                (e[1] + 2.0 * e2[1] + 2.0 * e3[1] + e4[1]) / 6.0,
                (e[2] + 2.0 * e2[2] + 2.0 * e3[2] + e4[2]) / 6.0,
            )
            q = quat_turn(q, 0.5 * dt * inv_lam, mean)
            nq = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
            q = (q[0] / nq, q[1] / nq, q[2] / nq, q[3] / nq)
            e = (
                e[0] + dt * (d1[0] + 2.0 * d2[0] + 2.0 * d3[0] + d4[0]) / 6.0,
                e[1] + dt * (d1[1] + 2.0 * d2[1] + 2.0 * d3[1] + d4[1]) / 6.0,
                e[2] + dt * (d1[2] + 2.0 * d2[2] + 2.0 * d3[2] + d4[2]) / 6.0,
            )
        self.x[a:b] = out_q
        self.xd[a:b] = out_w
        self._q, self._eta = q, (e[0], e[1], e[2])
