"""DMP weights from demonstrations, by ridge-regularised least squares on the basis of eq. (6).

Two ways:

- :func:`fit_weights`, :func:`fit_quaternion_weights`: the forcing term that reproduces a
  sampled motion, from its numerical derivatives (position: eqs. 3–4; orientation: Ude et al.
  2014). Exact for analytic motions (the minimum-jerk profile); a recorded one's noise is
  amplified by the differentiation.
- :func:`fit_rollout`: the weights whose rollout reproduces one or several sampled motions.
  The transformation system (eqs. 3–4) is linear in the weights: x(t) = x0 + (g − x0) A(t) +
  scale ∘ Σ_i ω_i B_i(t), with A the unforced unit step response and B_i the response to basis i
  alone (:func:`~tactile_dsl.motion.position_dmp.unit_rollout`, integrated as the controller
  integrates it), so the positions themselves are regressed on the B_i: no derivative is taken,
  noise is averaged instead of amplified, and the samples after λ (the goal, held) make the
  rollout come to rest at g. Several motions are time-aligned by phase, t/λ_k, each weighted
  equally. For an orientation, the motion is −2 log(g ∗ q̄(t)) towards 0 (Ude's error, whose
  dynamics are the position DMP's exactly for a rotation about one axis; the reproduction's
  error of a quaternion rollout says how well it holds otherwise).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..geometry import quat_conj, quat_log, quat_mul, quat_sign_continuous
from .basis import (
    POSITION_SCALE_FLOOR,
    ROTATION_SCALE_FLOOR,
    DmpConstants,
    FloatArray,
    fixed_scales,
    forcing_features,
    forcing_scale,
    minimum_jerk,
    phase,
)

__all__ = [
    "ROLLOUT_RIDGE",
    "ROLLOUT_SAMPLES",
    "ROLLOUT_SETTLE",
    "RolloutFit",
    "fit_quaternion_weights",
    "fit_rollout",
    "fit_weights",
    "least_squares",
    "minimum_jerk_weights",
]

RIDGE = 1e-9  # Tikhonov regularisation, relative to the mean diagonal of the normal equations
ROLLOUT_RIDGE = 1e-4  # fit_rollout's, relative to the mean diagonal of its normal equations
ROLLOUT_SAMPLES = 1000  # phase samples of each motion in fit_rollout over its λ
ROLLOUT_SETTLE = 0.5  # ... and the goal held over this share of λ after it


def least_squares(features: FloatArray, target: FloatArray) -> FloatArray:
    """Ridge-regularised least squares for features (T, N) and target (T,) or (T, D): the
    weights (N,) or (N, D), one column per degree of freedom."""
    a = features.T @ features
    a[np.diag_indices_from(a)] += RIDGE * max(float(np.trace(a)) / len(a), 1e-12)
    return np.asarray(np.linalg.solve(a, features.T @ target), dtype=np.float64)


def fit_weights(
    t: FloatArray,
    y: FloatArray,
    constants: DmpConstants,
    duration: float | None = None,
    scale_floor: float = POSITION_SCALE_FLOOR,
) -> tuple[FloatArray, float, FloatArray]:
    """Weights ω (D, N), λ [s] and the fixed scales (D,) (NaN: eq. 6) of a DMP reproducing
    ``y`` (T, D) or (T,) sampled at times ``t`` (T,) [s]; λ is the demonstration's duration
    unless given.

    The forcing term needed to reproduce the demonstration follows from eqs. (3)–(4),
    γ = λ² ÿ − α_z (β_z (g − y) − λ ẏ), and is regressed on the features of eq. (6), divided by
    the forcing scale of :func:`~tactile_dsl.motion.basis.forcing_scale`.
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
            weights[k] = least_squares(feats, gamma[:, k] / scale[k])
    return weights, lam, fixed


@functools.cache
def minimum_jerk_weights(constants: DmpConstants) -> FloatArray:
    """Weights (N,), read-only, that make a unit DMP follow the minimum-jerk profile over its
    duration (the motion of a primitive without learned weights)."""
    tau = np.linspace(0.0, 1.0, 2001)
    y, _, _ = minimum_jerk(tau)
    w, _, _ = fit_weights(tau, y, constants, duration=1.0, scale_floor=0.0)
    out: FloatArray = np.array(w[0], dtype=np.float64)
    out.flags.writeable = False
    return out


def fit_quaternion_weights(
    t: FloatArray,
    q: FloatArray,
    constants: DmpConstants,
    duration: float | None = None,
    scale_floor: float = ROTATION_SCALE_FLOOR,
) -> tuple[FloatArray, float, FloatArray]:
    """Weights (3, N), λ [s] and fixed scales (3,) of a quaternion DMP reproducing the unit
    quaternions q (T, 4) at times t (T,) [s]. The target is Ude et al.'s
    λ η̇ − α_z (β_z 2 log(g ∗ q̄) − η), with η = λ ω from the relative rotation of neighbouring
    samples (centred differences)."""
    t = np.asarray(t, float)
    q = quat_sign_continuous(np.asarray(q, float))
    lam = float(t[-1] - t[0]) if duration is None else duration
    tt = t - t[0]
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
            weights[k] = least_squares(feats, target[:, k] / scale[k])
    return weights, lam, fixed


@dataclass(frozen=True)
class RolloutFit:
    """The weights (D, N) and fixed scales (D,) (NaN: eq. 6) of :func:`fit_rollout`, with the
    regulariser used and the condition number of the regularised normal equations."""

    weights: FloatArray
    fixed_scale: FloatArray
    ridge: float
    condition: float


def fit_rollout(
    motions: Sequence[FloatArray],
    duration: float,
    constants: DmpConstants,
    scale_floor: float,
    ridge: float = ROLLOUT_RIDGE,
    dt: float = 1e-3,
    fixed: FloatArray | None = None,
) -> RolloutFit:
    """Weights of one DMP of λ = ``duration`` [s] whose rollouts, from each motion's first row
    to its last (its goal), reproduce the ``motions`` (each (T_k, D), sampled uniformly over
    its own duration; aligned by phase). The regulariser is ``ridge`` times the mean diagonal
    of the normal equations (a scale-free rule: the same share of the data's own weight for
    any λ, N or number of motions). The fixed scales (D,) are ``fixed`` where given (NaN: eq.
    6), else they follow the median span of the motions (``scale_floor``:
    :func:`~tactile_dsl.motion.basis.fixed_scales`)."""
    from .position_dmp import unit_rollout

    if not motions:
        raise ValueError("no motion to fit")
    dim = motions[0].shape[1]
    n = constants.n_basis
    unit = unit_rollout(np.eye(n), duration, constants, dt, settle=ROLLOUT_SETTLE)
    rows_in = round(duration / dt)  # row of λ
    a = unit.a[:, 0]
    b = unit.b  # (T, N): B_i
    tail = np.linspace(rows_in, len(a) - 1, ROLLOUT_SAMPLES // 4).round().astype(int)
    head = np.linspace(0, rows_in, ROLLOUT_SAMPLES).round().astype(int)
    rows = np.concatenate((head, tail))
    feats = b[rows]
    spans = np.array([m[-1] - m[0] for m in motions])
    if fixed is None:
        fixed = fixed_scales(np.median(spans, axis=0), scale_floor)
    lhs = np.zeros((dim, n, n))
    rhs = np.zeros((dim, n))
    gram = feats.T @ feats
    for m in motions:
        x0, g = m[0], m[-1]
        idx = np.linspace(0.0, len(m) - 1.0, ROLLOUT_SAMPLES)
        lo = np.floor(idx).astype(int)
        hi = np.minimum(lo + 1, len(m) - 1)
        frac = (idx - lo)[:, None]
        sampled = m[lo] * (1.0 - frac) + m[hi] * frac
        y = np.vstack((sampled, np.tile(g, (len(tail), 1))))
        span = g - x0
        scale = forcing_scale(span, fixed)
        for k in range(dim):
            if abs(scale[k]) <= 1e-12:
                continue
            target = (y[:, k] - x0[k] - span[k] * a[rows]) / scale[k]
            lhs[k] += gram
            rhs[k] += feats.T @ target
    weights = np.zeros((dim, n))
    mean_diag = float(np.trace(gram)) / n * len(motions)
    reg = ridge * max(mean_diag, 1e-300) * np.eye(n)
    condition = float(np.linalg.cond(gram * len(motions) + reg))
    for k in range(dim):
        if np.any(lhs[k]):
            weights[k] = np.linalg.solve(lhs[k] + reg, rhs[k])
    return RolloutFit(weights, fixed, ridge, condition)
