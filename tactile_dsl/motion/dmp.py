"""Discrete dynamic movement primitives: eqs. (3)–(7) of the seed, and Ude et al.'s (2014)
unit-quaternion DMP for orientation, on one shared phase.

Notation and units (Ijspeert et al. 2013; the seed):

- transformation system, eqs. (3)–(4): λ ż = α_z (β_z (g − x) − z) + γ(s),  λ ẋ = z;
- canonical system, eq. (5): λ ṡ = −α_s s, s(0) = 1, so s(t) = exp(−α_s t / λ) exactly;
- forcing term, eqs. (6)–(7): γ(s) = Σ ω_i ψ_i(s) / Σ ψ_i(s) · s · (g − x0),
  ψ_i(s) = exp(−(s − c_i)² / (2 δ_i²)), centres c_i equally spaced in time;
- orientation (Ude et al. 2014): λ η̇ = α_z (β_z 2 log(g ∗ q̄) − η) + D_o Σ ω_i ψ_i / Σ ψ_i · s,
  λ q̇ = ½ η ∗ q, with D_o = diag(2 log(g ∗ q̄0)); η = λ ω, ω the angular velocity [rad/s] in
  the frame the quaternions are expressed in. Position and orientation share the phase s, so
  they never drift apart and finish together.

λ is the duration [s]; x, g, x0 in [m] (or any unit for the 1-D DMP); quaternions (w, x, y, z).
Defaults are the literature's: α_z = 25, β_z = α_z / 4 (critical damping), α_s = 4.6 (the phase
decays to 1% over λ), N = 25.

Eq. (6) scales the forcing term by (g − x0) (Ude's D_o for orientation), so it cannot shape an
axis whose demonstration returns to where it started: the scale is zero there. A fit therefore
marks such axes (demonstrated span below 1 mm, or 0.01 rad): their forcing is scaled by that
fixed constant instead, so the demonstrated shape is replayed as it was, whatever g − x0 is at
run time. The choice is made once, at the fit, and stored with the weights; nothing switches
while a skill runs. Every other axis is eq. (6) exactly, and so is the minimum-jerk profile used
when no weights are learned (which keeps an orientation DMP on the geodesic).

Linearity makes look-ups cheap: with A(t) the unforced unit step response and B(t) the
response to the forcing alone (zero goal), x(t) = x0 + (g − x0) A(t) + s B(t);
:func:`unit_rollout` computes ξ = A + B (and A), once per primitive.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

__all__ = [
    "DEFAULT_ALPHA_S",
    "DEFAULT_ALPHA_Z",
    "DEFAULT_N_BASIS",
    "DmpConstants",
    "DmpRollout",
    "PositionDmp",
    "QuaternionDmp",
    "QuaternionIntegration",
    "UnitRollout",
    "basis_centres",
    "basis_widths",
    "fit_quaternion_weights",
    "fit_weights",
    "forcing_features",
    "minimum_jerk",
    "minimum_jerk_weights",
    "phase",
    "quat_conj",
    "quat_exp",
    "quat_log",
    "quat_mul",
    "unit_rollout",
]

FloatArray = npt.NDArray[np.float64]
Integration = Literal["euler", "rk4"]

DEFAULT_ALPHA_Z = 25.0
DEFAULT_ALPHA_S = 4.6
DEFAULT_N_BASIS = 25
POSITION_SCALE_FLOOR = 1e-3  # [m], for learned weights
ROTATION_SCALE_FLOOR = 1e-2  # [rad], for learned weights
_RIDGE = 1e-9  # relative Tikhonov regularisation of the weight fit


@dataclass(frozen=True, slots=True)
class DmpConstants:
    """The constants of eqs. (3)–(7) that are not learned."""

    n_basis: int = DEFAULT_N_BASIS
    alpha_z: float = DEFAULT_ALPHA_Z
    beta_z: float = DEFAULT_ALPHA_Z / 4.0
    alpha_s: float = DEFAULT_ALPHA_S

    def __post_init__(self) -> None:
        if self.n_basis < 2:
            raise ValueError("a DMP needs at least 2 basis functions")
        if min(self.alpha_z, self.beta_z, self.alpha_s) <= 0:
            raise ValueError("α_z, β_z and α_s must be positive")


# --------------------------------------------------------------------------- pure functions


def phase(t: FloatArray | float, duration: float, alpha_s: float) -> FloatArray:
    """s(t) of eq. (5), integrated exactly: exp(−α_s t / λ)."""
    return np.exp(-alpha_s * np.asarray(t, dtype=float) / duration)


def basis_centres(n: int, alpha_s: float) -> FloatArray:
    """c_i of eq. (7): equally spaced in time over the duration, hence exponentially in s."""
    return np.exp(-alpha_s * np.linspace(0.0, 1.0, n))


def basis_widths(centres: FloatArray) -> FloatArray:
    """δ_i of eq. (7): neighbouring basis functions cross near half height."""
    gaps = np.abs(np.diff(centres))
    return 0.55 * np.concatenate((gaps, gaps[-1:]))


def forcing_features(s: FloatArray, constants: DmpConstants) -> FloatArray:
    """(T, N): ψ_i(s) s / Σ_j ψ_j(s), so that γ = features @ ω · (g − x0) (eq. 6)."""
    c = basis_centres(constants.n_basis, constants.alpha_s)
    d = basis_widths(c)
    psi = np.exp(-((s[:, None] - c[None, :]) ** 2) / (2.0 * d[None, :] ** 2))
    total = psi.sum(axis=1, keepdims=True)
    return np.asarray(psi * s[:, None] / np.maximum(total, 1e-300), dtype=np.float64)


def _least_squares(features: FloatArray, target: FloatArray) -> FloatArray:
    """Ridge-regularised least squares, one column of ``target`` per degree of freedom."""
    a = features.T @ features
    a[np.diag_indices_from(a)] += _RIDGE * max(float(np.trace(a)) / len(a), 1e-12)
    return np.asarray(np.linalg.solve(a, features.T @ target), dtype=np.float64)


def forcing_scale(span: FloatArray, fixed: FloatArray | None) -> FloatArray:
    """The per-axis scale of the forcing term: g − x0 (eq. 6), or the axis' fixed scale where
    the fit gave it one (``fixed`` is NaN elsewhere, or None for pure eq. 6)."""
    span = np.asarray(span, float)
    if fixed is None:
        return span
    return np.where(np.isnan(fixed), span, fixed)


def fixed_scales(span: FloatArray, floor: float) -> FloatArray:
    """For a fit: NaN (eq. 6) where |span| ≥ ``floor``, the floor itself where smaller."""
    span = np.asarray(span, float)
    return (
        np.where(np.abs(span) >= floor, np.nan, floor) if floor > 0 else np.full_like(span, np.nan)
    )


def minimum_jerk(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The minimum-jerk profile from 0 to 1 over τ ∈ [0, 1], and its first two derivatives."""
    t = np.clip(tau, 0.0, 1.0)
    y = t**3 * (10 - 15 * t + 6 * t**2)
    yd = 30 * t**2 * (1 - t) ** 2
    ydd = 60 * t * (1 - t) * (1 - 2 * t)
    return y, yd, ydd


def fit_weights(
    t: FloatArray,
    y: FloatArray,
    constants: DmpConstants,
    duration: float | None = None,
    scale_floor: float = POSITION_SCALE_FLOOR,
) -> tuple[FloatArray, float, FloatArray]:
    """Weights ω (D, N), λ [s] and the fixed scales (D,) (NaN: eq. 6) of a DMP reproducing
    ``y`` (T, D) sampled at times ``t`` (T,).

    The forcing term needed to reproduce the demonstration follows from eqs. (3)–(4),
    γ = λ² ÿ − α_z (β_z (g − y) − λ ẏ), and is regressed on the features of eq. (6) by least
    squares, with the forcing scale of :func:`forcing_scale`.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if len(t) < 3 or len(t) != len(y):
        raise ValueError("a demonstration needs at least 3 samples, as many times as positions")
    lam = float(t[-1] - t[0]) if duration is None else duration
    if lam <= 0:
        raise ValueError("the demonstration must have a positive duration")
    tt = t - t[0]
    yd = np.gradient(y, tt, axis=0)
    ydd = np.gradient(yd, tt, axis=0)
    x0, g = y[0], y[-1]
    a, b = constants.alpha_z, constants.beta_z
    gamma = lam**2 * ydd - a * (b * (g - y) - lam * yd)
    feats = forcing_features(phase(tt, lam, constants.alpha_s), constants)
    fixed = fixed_scales(g - x0, scale_floor)
    scale = forcing_scale(g - x0, fixed)
    weights = np.zeros((y.shape[1], constants.n_basis))
    for k in range(y.shape[1]):
        if abs(scale[k]) > 1e-12:
            weights[k] = _least_squares(feats, gamma[:, k] / scale[k])
    return weights, lam, fixed


@functools.cache
def minimum_jerk_weights(constants: DmpConstants) -> FloatArray:
    """Weights (N,) that make a unit DMP follow the minimum-jerk profile over its duration."""
    tau = np.linspace(0.0, 1.0, 2001)
    y, _, _ = minimum_jerk(tau)
    w, _, _ = fit_weights(tau, y, constants, duration=1.0, scale_floor=0.0)
    out: FloatArray = np.array(w[0], dtype=np.float64)
    out.flags.writeable = False
    return out


# --------------------------------------------------------------------------- quaternions


def quat_mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product a ∗ b of (..., 4) arrays, (w, x, y, z)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        axis=-1,
    )


def quat_conj(q: FloatArray) -> FloatArray:
    out: FloatArray = np.asarray(q, float) * np.array([1.0, -1.0, -1.0, -1.0])
    return out


def quat_log(q: FloatArray) -> FloatArray:
    """log of unit quaternions (..., 4) -> (..., 3), half the rotation vector, the short way
    round (q and −q are the same rotation)."""
    q = np.asarray(q, float)
    q = np.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = np.arctan2(n, q[..., :1])
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(n > 1e-12, angle / np.where(n > 1e-12, n, 1.0), 1.0)
    return np.asarray(v * k, dtype=np.float64)


def quat_exp(r: FloatArray) -> FloatArray:
    """exp of (..., 3) vectors -> unit quaternions; exp(ω dt / 2) turns by ω dt."""
    r = np.asarray(r, float)
    n = np.linalg.norm(r, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(n > 1e-12, np.sin(n) / np.where(n > 1e-12, n, 1.0), 1.0)
    return np.concatenate((np.cos(n), r * k), axis=-1)


# --------------------------------------------------------------------------- rollouts


@dataclass(frozen=True, slots=True)
class UnitRollout:
    """ξ(t), ξ̇(t), ξ̈(t) of a DMP from 0 to 1 (per degree of freedom), sampled every ``dt``;
    row k is time k·dt. x(t) = x0 + (g − x0) ξ(t) for any x0, g (eq. 6 is linear in both)."""

    dt: float
    duration: float
    y: FloatArray  # (T, D) ξ = A + B
    yd: FloatArray  # (T, D) [1/s]
    ydd: FloatArray  # (T, D) [1/s²]
    a: FloatArray  # (T, 1) A, the unforced unit step response
    ad: FloatArray  # (T, 1) [1/s]
    add: FloatArray  # (T, 1) [1/s²]
    b: FloatArray  # (T, D) B = ξ − A, the response to the forcing alone
    bd: FloatArray  # (T, D) [1/s]
    bdd: FloatArray  # (T, D) [1/s²]

    def scaled(
        self, span: FloatArray, scale: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """x − x0, ẋ, ẍ for x0 + span A + scale B (span, scale: (D,))."""
        y = self.a * span + self.b * scale
        yd = self.ad * span + self.bd * scale
        ydd = self.add * span + self.bdd * scale
        return y, yd, ydd


def _rhs(
    y: FloatArray,
    z: FloatArray,
    s: float,
    w: FloatArray,
    c: FloatArray,
    d: FloatArray,
    k: DmpConstants,
) -> tuple[FloatArray, FloatArray]:
    """λ·(ẏ, ż) of the unit DMP (x0 = 0, g = 1) for weights (D, N)."""
    psi = np.exp(-((s - c) ** 2) / (2.0 * d**2))
    f = (w @ psi) / max(float(psi.sum()), 1e-300) * s
    return z, k.alpha_z * (k.beta_z * (1.0 - y) - z) + f


def unit_rollout(
    weights: FloatArray,
    duration: float,
    constants: DmpConstants,
    dt: float = 1e-3,
    integration: Integration = "euler",
    settle: float = 0.5,
) -> UnitRollout:
    """Integrate eqs. (3)–(5) from x0 = 0 to g = 1 for ``weights`` (D, N) or (N,).

    Integration is explicit Euler as in the seed (or classical RK4), for ``duration`` λ plus
    ``settle``·λ, over which the DMP converges onto its goal.
    """
    w = np.atleast_2d(np.asarray(weights, float))
    w = np.vstack((w, np.zeros((1, w.shape[1]))))  # last row: unforced, A(t)
    c = basis_centres(constants.n_basis, constants.alpha_s)
    d = basis_widths(c)
    n = round(duration * (1.0 + settle) / dt) + 1
    ys = np.zeros((n, w.shape[0]))
    zs = np.zeros_like(ys)
    y = np.zeros(w.shape[0])
    z = np.zeros(w.shape[0])
    h = dt / duration  # time step in units of λ
    for i in range(n):
        ys[i], zs[i] = y, z
        s = math.exp(-constants.alpha_s * i * dt / duration)
        if integration == "euler":
            dy, dz = _rhs(y, z, s, w, c, d, constants)
            y, z = y + h * dy, z + h * dz
        else:
            s_half = s * math.exp(-constants.alpha_s * 0.5 * h)
            s_next = s * math.exp(-constants.alpha_s * h)
            k1y, k1z = _rhs(y, z, s, w, c, d, constants)
            k2y, k2z = _rhs(y + 0.5 * h * k1y, z + 0.5 * h * k1z, s_half, w, c, d, constants)
            k3y, k3z = _rhs(y + 0.5 * h * k2y, z + 0.5 * h * k2z, s_half, w, c, d, constants)
            k4y, k4z = _rhs(y + h * k3y, z + h * k3z, s_next, w, c, d, constants)
            y = y + h / 6.0 * (k1y + 2 * k2y + 2 * k3y + k4y)
            z = z + h / 6.0 * (k1z + 2 * k2z + 2 * k3z + k4z)
    yd = zs / duration
    ydd = np.gradient(yd, dt, axis=0)
    parts = (ys[:, :-1], yd[:, :-1], ydd[:, :-1], ys[:, -1:], yd[:, -1:], ydd[:, -1:])
    parts += tuple(p - a for p, a in zip(parts[:3], parts[3:], strict=True))
    out = tuple(np.ascontiguousarray(p) for p in parts)
    for a in out:
        a.flags.writeable = False
    return UnitRollout(dt, duration, *out)


@dataclass(frozen=True, slots=True)
class DmpRollout:
    """A sampled trajectory: row k is time k·dt."""

    dt: float
    x: FloatArray  # (T, D) positions, or (T, 4) quaternions
    xd: FloatArray  # (T, D) velocities, or (T, 3) angular velocities [rad/s]
    xdd: FloatArray  # (T, D) accelerations, or (T, 3) angular accelerations


class PositionDmp:
    """A D-dimensional discrete DMP (eqs. 3–7); D = 3 for a position, 1 for a scalar."""

    def __init__(
        self,
        weights: FloatArray,
        duration: float,
        constants: DmpConstants = DmpConstants(),
        fixed_scale: FloatArray | None = None,
    ) -> None:
        w = np.atleast_2d(np.asarray(weights, float))
        if w.shape[1] != constants.n_basis:
            raise ValueError(
                f"weights have {w.shape[1]} columns, the DMP has N = {constants.n_basis}"
            )
        if duration <= 0:
            raise ValueError("duration must be positive")
        self.weights = w
        self.duration = duration
        self.constants = constants
        self.fixed_scale = fixed_scale

    @classmethod
    def fit(
        cls, t: FloatArray, x: FloatArray, constants: DmpConstants = DmpConstants()
    ) -> PositionDmp:
        """Least-squares fit to a demonstration x (T, D) at times t (T,); λ is its duration."""
        w, lam, fixed = fit_weights(t, x, constants)
        return cls(w, lam, constants, fixed)

    @classmethod
    def minimum_jerk(
        cls, dim: int, duration: float, constants: DmpConstants = DmpConstants()
    ) -> PositionDmp:
        """A DMP that follows the minimum-jerk profile over ``duration``."""
        return cls(np.tile(minimum_jerk_weights(constants), (dim, 1)), duration, constants)

    def with_duration(self, duration: float) -> PositionDmp:
        """Temporal scaling: the same shape over another duration λ."""
        return PositionDmp(self.weights, duration, self.constants, self.fixed_scale)

    def unit(
        self, dt: float = 1e-3, integration: Integration = "euler", settle: float = 0.5
    ) -> UnitRollout:
        return unit_rollout(self.weights, self.duration, self.constants, dt, integration, settle)

    def rollout(
        self,
        x0: FloatArray,
        g: FloatArray,
        dt: float = 1e-3,
        integration: Integration = "euler",
        settle: float = 0.5,
    ) -> DmpRollout:
        u = self.unit(dt, integration, settle)
        span = np.asarray(g, float) - np.asarray(x0, float)
        y, yd, ydd = u.scaled(span, forcing_scale(span, self.fixed_scale))
        return DmpRollout(dt, np.asarray(x0, float) + y, yd, ydd)

    def start(self, x0: FloatArray, g: FloatArray) -> DmpState:
        """Online integration, one step at a time, with a goal that may change on the way."""
        return DmpState(self, np.asarray(x0, float), np.asarray(g, float))


class DmpState:
    """The state of an online DMP (x, z, s); ``set_goal`` changes g while it runs."""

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

    @property
    def xd(self) -> FloatArray:
        return self.z / self.dmp.duration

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


def fit_quaternion_weights(
    t: FloatArray,
    q: FloatArray,
    constants: DmpConstants,
    duration: float | None = None,
    scale_floor: float = ROTATION_SCALE_FLOOR,
) -> tuple[FloatArray, float, FloatArray]:
    """Weights (3, N), λ and fixed scales (3,) of a quaternion DMP reproducing q (T, 4) at
    times t (T,)."""
    t = np.asarray(t, float)
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    # make the sequence continuous (q and −q are the same rotation)
    signs = np.cumprod(np.where(np.sum(q[1:] * q[:-1], axis=1) < 0, -1.0, 1.0))
    q[1:] *= signs[:, None]
    lam = float(t[-1] - t[0]) if duration is None else duration
    tt = t - t[0]
    # ω from the relative rotation of neighbouring samples, centred differences
    rel = quat_mul(q[1:], quat_conj(q[:-1]))
    omega_mid = 2.0 * quat_log(rel) / np.diff(tt)[:, None]
    omega = np.vstack((omega_mid[:1], 0.5 * (omega_mid[1:] + omega_mid[:-1]), omega_mid[-1:]))
    eta = lam * omega
    eta_dot = np.gradient(eta, tt, axis=0)
    g = q[-1]
    err = 2.0 * quat_log(quat_mul(g[None, :], quat_conj(q)))
    target = lam * eta_dot - constants.alpha_z * (constants.beta_z * err - eta)
    span = 2.0 * quat_log(quat_mul(g, quat_conj(q[0])))
    fixed = fixed_scales(span, scale_floor)
    scale = forcing_scale(span, fixed)
    feats = forcing_features(phase(tt, lam, constants.alpha_s), constants)
    weights = np.zeros((3, constants.n_basis))
    for k in range(3):
        if abs(scale[k]) > 1e-12:
            weights[k] = _least_squares(feats, target[:, k] / scale[k])
    return weights, lam, fixed


class QuaternionDmp:
    """Ude et al.'s (2014) unit-quaternion DMP: it lives on SO(3), keeps unit norm, and goes the
    short way round. Angular velocities are in the frame the quaternions are expressed in."""

    def __init__(
        self,
        weights: FloatArray,
        duration: float,
        constants: DmpConstants = DmpConstants(),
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
        cls, t: FloatArray, q: FloatArray, constants: DmpConstants = DmpConstants()
    ) -> QuaternionDmp:
        w, lam, fixed = fit_quaternion_weights(t, q, constants)
        return cls(w, lam, constants, fixed)

    @classmethod
    def minimum_jerk(
        cls, duration: float, constants: DmpConstants = DmpConstants()
    ) -> QuaternionDmp:
        return cls(np.tile(minimum_jerk_weights(constants), (3, 1)), duration, constants)

    def with_duration(self, duration: float) -> QuaternionDmp:
        return QuaternionDmp(self.weights, duration, self.constants, self.fixed_scale)

    def rollout(
        self,
        q0: FloatArray,
        g: FloatArray,
        dt: float = 1e-3,
        integration: Integration = "euler",
        settle: float = 0.5,
    ) -> DmpRollout:
        """Integrate from q0 to g; Euler as in the seed, or RK4 on the Lie algebra (the stages'
        angular velocities combined as in RK4, each applied through the exponential map)."""
        run = QuaternionIntegration(self, dt, integration, settle)
        run.reset(q0, g)
        run.advance(run.n)
        return DmpRollout(dt, run.x.copy(), run.xd.copy(), run.xdd.copy())


class QuaternionIntegration:
    """A :class:`QuaternionDmp`'s rollout integrated a chunk of rows at a time into buffers
    allocated once, so that a long rollout whose goal is known only when a primitive starts can
    be spread over many control periods (:class:`~tactile_dsl.motion.trajectory.PrimitiveMotion`).

    Row i of ``x`` (unit quaternions), ``xd`` (angular velocity [rad/s]) and ``xdd`` (angular
    acceleration [rad/s²], central differences of ``xd`` as :func:`numpy.gradient`) is time i·dt.
    ``ready`` rows are final; :meth:`advance` integrates more. The result does not depend on how
    the rows are chunked.
    """

    def __init__(
        self, dmp: QuaternionDmp, dt: float, integration: Integration, settle: float
    ) -> None:
        self.dmp = dmp
        self.dt = dt
        self.integration: Integration = integration
        k = dmp.constants
        self.n = round(dmp.duration * (1.0 + settle) / dt) + 1
        self.x = np.zeros((self.n, 4))
        self.xd = np.zeros((self.n, 3))
        self.xdd = np.zeros((self.n, 3))
        self._c = basis_centres(k.n_basis, k.alpha_s)
        self._d = basis_widths(self._c)
        self._g = (1.0, 0.0, 0.0, 0.0)
        self._scale = np.ones(3)
        self._q = (1.0, 0.0, 0.0, 0.0)
        self._eta = (0.0, 0.0, 0.0)
        self.rows = 0  # rows of x and xd integrated
        self.ready = 0  # rows of x, xd and xdd final

    def reset(self, q0: FloatArray, g: FloatArray) -> None:
        """Start a rollout from q0 to g (no rows integrated yet)."""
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
        """Integrate until at least ``ready`` rows are final."""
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
        """The Euler integration of rows [a, b), in scalar arithmetic: the chunk's forcing terms
        at once (they depend on the phase only), the quaternion algebra of each step in plain
        floats (about 20 times faster than numpy on single quaternions)."""
        k, lam, dt = self.dmp.constants, self.dmp.duration, self.dt
        s = np.exp(-k.alpha_s * np.arange(a, b) * dt / lam)
        forcing = (forcing_features(s, k) @ self.dmp.weights.T) * self._scale  # (b - a, 3)
        az, bz = k.alpha_z, k.beta_z
        g, q = self._g, self._q
        e0, e1, e2 = self._eta  # η
        inv_lam, h = 1.0 / lam, 0.5 * dt / lam
        out_q: list[tuple[float, float, float, float]] = []
        out_w: list[tuple[float, float, float]] = []
        for fx, fy, fz in forcing.tolist():
            out_q.append(q)
            out_w.append((e0 * inv_lam, e1 * inv_lam, e2 * inv_lam))
            r0, r1, r2 = _rotation_error(g, q)
            d0 = (az * (bz * r0 - e0) + fx) * inv_lam
            d1 = (az * (bz * r1 - e1) + fy) * inv_lam
            d2 = (az * (bz * r2 - e2) + fz) * inv_lam
            q = _turn(q, h, (e0, e1, e2))  # q ← exp(dt η / (2 λ)) ∗ q
            norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
            q = (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)
            e0, e1, e2 = e0 + dt * d0, e1 + dt * d1, e2 + dt * d2
        self.x[a:b] = out_q
        self.xd[a:b] = out_w
        self._q, self._eta = q, (e0, e1, e2)

    def _rk4(self, a: int, b: int) -> None:
        """RK4 on the Lie algebra for rows [a, b): the stages' angular velocities combined as in
        RK4, each applied through the exponential map; scalar arithmetic as in :meth:`_euler`
        (the forcing of each stage's phase for the chunk at once)."""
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
        out_q: list[tuple[float, float, float, float]] = []
        out_w: list[tuple[float, float, float]] = []

        def deta(
            q_: tuple[float, float, float, float],
            e_: tuple[float, float, float],
            fs: list[float],
        ) -> tuple[float, float, float]:
            r0, r1, r2 = _rotation_error(g, q_)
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
            q2 = _turn(q, 0.25 * dt * inv_lam, e)
            d2 = deta(q2, e2, f2[i])
            e3 = (e[0] + 0.5 * dt * d2[0], e[1] + 0.5 * dt * d2[1], e[2] + 0.5 * dt * d2[2])
            q3 = _turn(q, 0.25 * dt * inv_lam, e2)
            d3 = deta(q3, e3, f2[i])
            e4 = (e[0] + dt * d3[0], e[1] + dt * d3[1], e[2] + dt * d3[2])
            q4 = _turn(q, 0.5 * dt * inv_lam, e3)
            d4 = deta(q4, e4, f4[i])
            mean = (
                (e[0] + 2.0 * e2[0] + 2.0 * e3[0] + e4[0]) / 6.0,
                (e[1] + 2.0 * e2[1] + 2.0 * e3[1] + e4[1]) / 6.0,
                (e[2] + 2.0 * e2[2] + 2.0 * e3[2] + e4[2]) / 6.0,
            )
            q = _turn(q, 0.5 * dt * inv_lam, mean)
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


def _rotation_error(
    g: tuple[float, float, float, float], q: tuple[float, float, float, float]
) -> tuple[float, float, float]:
    """2 log(g ∗ q̄), the short way round, in floats."""
    gw, gx, gy, gz = g
    qw, qx, qy, qz = q
    rw = gw * qw + gx * qx + gy * qy + gz * qz
    rx = -gw * qx + gx * qw - gy * qz + gz * qy
    ry = -gw * qy + gx * qz + gy * qw - gz * qx
    rz = -gw * qz - gx * qy + gy * qx + gz * qw
    if rw < 0.0:
        rw, rx, ry, rz = -rw, -rx, -ry, -rz
    nv = math.sqrt(rx * rx + ry * ry + rz * rz)
    c = 2.0 * math.atan2(nv, rw) / nv if nv > 1e-12 else 2.0
    return c * rx, c * ry, c * rz


def _turn(
    q: tuple[float, float, float, float], h: float, v: tuple[float, float, float]
) -> tuple[float, float, float, float]:
    """exp(h v) ∗ q in floats (h v: half the rotation vector)."""
    ax, ay, az = h * v[0], h * v[1], h * v[2]
    na = math.sqrt(ax * ax + ay * ay + az * az)
    if na > 1e-12:
        sk = math.sin(na) / na
        pw, px, py, pz = math.cos(na), ax * sk, ay * sk, az * sk
    else:
        pw, px, py, pz = math.cos(na), ax, ay, az
    qw, qx, qy, qz = q
    return (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    )
