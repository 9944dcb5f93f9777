"""The unit rollout of eqs. (3)–(5) as plain Python and numpy, step by step: the reference the
compiled rollout (``tactile_dsl/motion/native_dmp.cpp``) is held to."""

from __future__ import annotations

import math

import numpy as np

from tactile_dsl.motion.basis import DmpConstants, basis_centres, basis_widths


def _rhs(
    y: np.ndarray,
    z: np.ndarray,
    s: float,
    w: np.ndarray,
    c: np.ndarray,
    d: np.ndarray,
    k: DmpConstants,
) -> tuple[np.ndarray, np.ndarray]:
    """λ·(ẏ, ż) of the unit DMP (x0 = 0, g = 1) for weights (D, N)."""
    psi = np.exp(-((s - c) ** 2) / (2.0 * d**2))
    f = (w @ psi) / max(float(psi.sum()), 1e-300) * s
    return z, k.alpha_z * (k.beta_z * (1.0 - y) - z) + f


def reference_unit_rollout(
    weights: np.ndarray,
    duration: float,
    constants: DmpConstants,
    dt: float,
    integration: str,
    settle: float,
) -> tuple[np.ndarray, np.ndarray]:
    """ξ (n, D + 1) and λ ξ̇ (n, D + 1): the weights' rows, then the unforced A(t)."""
    w = np.atleast_2d(np.asarray(weights, float))
    w = np.vstack((w, np.zeros((1, w.shape[1]))))
    c = basis_centres(constants.n_basis, constants.alpha_s)
    d = basis_widths(c)
    n = round(duration * (1.0 + settle) / dt) + 1
    ys = np.zeros((n, w.shape[0]))
    zs = np.zeros_like(ys)
    y = np.zeros(w.shape[0])
    z = np.zeros(w.shape[0])
    h = dt / duration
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
    return ys, zs
