"""DMP weights from demonstrations, by ridge-regularised least squares on the basis of eq. (6).

Two ways:

- :func:`fit_weights`, :func:`fit_quaternion_weights`: the forcing term that reproduces a
  sampled motion, from its numerical derivatives (position: eqs. 3–4; orientation: Ude et al.
  2014). Exact for analytic motions (the minimum-jerk profile); a recorded one's noise is
  amplified by the differentiation.
- :func:`~tactile_dsl.motion.rollout_fit.fit_rollout`: the weights whose rollout reproduces
  recorded motions, without differentiating them (what ``tskill teach`` uses).
"""

from __future__ import annotations

import functools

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

__all__ = ["fit_quaternion_weights", "fit_weights", "least_squares", "minimum_jerk_weights"]

RIDGE = 1e-9  # Tikhonov regularisation, relative to the mean diagonal of the normal equations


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
