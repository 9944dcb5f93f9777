"""The DMP's canonical system, basis functions and forcing-term scale: eqs. (5)–(7) of the seed,
shared by the position and the quaternion DMP (Ijspeert et al. 2013; Ude et al. 2014).

- canonical system, eq. (5): λ ṡ = −α_s s, s(0) = 1, so s(t) = exp(−α_s t / λ) exactly;
- forcing term, eqs. (6)–(7): γ(s) = Σ ω_i ψ_i(s) / Σ ψ_i(s) · s · (g − x0),
  ψ_i(s) = exp(−(s − c_i)² / (2 δ_i²)), centres c_i equally spaced in time.

λ is the duration [s]. Defaults are the literature's: α_z = 25, β_z = α_z / 4 (critical
damping), α_s = 4.6 (the phase decays to 1 % over λ), N = 25 basis functions.

Eq. (6) scales the forcing term by (g − x0) (Ude's D_o = diag(2 log(g ∗ q̄0)) for orientation),
so it cannot shape an axis whose demonstration returns to where it started: the scale is zero
there. A fit therefore marks such axes (demonstrated span below :data:`POSITION_SCALE_FLOOR` or
:data:`ROTATION_SCALE_FLOOR`): their forcing is scaled by that fixed constant instead, so the
demonstrated shape is replayed as it was, whatever g − x0 is at run time. The choice is made
once, at the fit, and stored with the weights (a "fixed scale", NaN on eq. 6 axes); nothing
switches while a skill runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

__all__ = [
    "DEFAULT_ALPHA_S",
    "DEFAULT_ALPHA_Z",
    "DEFAULT_CONSTANTS",
    "DEFAULT_N_BASIS",
    "POSITION_SCALE_FLOOR",
    "ROTATION_SCALE_FLOOR",
    "DmpConstants",
    "DmpRollout",
    "Integration",
    "basis_centres",
    "basis_widths",
    "fixed_scales",
    "forcing_features",
    "forcing_scale",
    "minimum_jerk",
    "phase",
]

FloatArray = npt.NDArray[np.float64]
Integration = Literal["euler", "rk4"]  # explicit Euler as in the seed, or classical RK4

DEFAULT_ALPHA_Z = 25.0
DEFAULT_ALPHA_S = 4.6
DEFAULT_N_BASIS = 25
POSITION_SCALE_FLOOR = 1e-3  # [m]: a learned axis spanning less gets a fixed forcing scale
ROTATION_SCALE_FLOOR = 1e-2  # [rad]: the same for a learned orientation axis


@dataclass(frozen=True, slots=True)
class DmpConstants:
    """The constants of eqs. (3)–(7) that are not learned (hashable: tables are cached by it)."""

    n_basis: int = DEFAULT_N_BASIS  # N ≥ 2
    alpha_z: float = DEFAULT_ALPHA_Z  # α_z > 0
    beta_z: float = DEFAULT_ALPHA_Z / 4.0  # β_z > 0
    alpha_s: float = DEFAULT_ALPHA_S  # α_s > 0

    def __post_init__(self) -> None:
        if self.n_basis < 2:
            raise ValueError("a DMP needs at least 2 basis functions")
        if min(self.alpha_z, self.beta_z, self.alpha_s) <= 0:
            raise ValueError("α_z, β_z and α_s must be positive")


DEFAULT_CONSTANTS = DmpConstants()  # the literature's constants (see the module docstring)


@dataclass(frozen=True, slots=True)
class DmpRollout:
    """A sampled trajectory: row k is time k·dt [s]."""

    dt: float  # [s]
    x: FloatArray  # (T, D) positions, or (T, 4) unit quaternions
    xd: FloatArray  # (T, D) velocities, or (T, 3) angular velocities [rad/s]
    xdd: FloatArray  # (T, D) accelerations, or (T, 3) angular accelerations [rad/s²]


def phase(t: FloatArray | float, duration: float, alpha_s: float) -> FloatArray:
    """s(t) of eq. (5), integrated exactly: exp(−α_s t / λ); t and λ in [s]."""
    return np.exp(-alpha_s * np.asarray(t, dtype=float) / duration)


def basis_centres(n: int, alpha_s: float) -> FloatArray:
    """c_i (n,) of eq. (7): equally spaced in time over the duration, hence exponentially in s."""
    return np.exp(-alpha_s * np.linspace(0.0, 1.0, n))


def basis_widths(centres: FloatArray) -> FloatArray:
    """δ_i (n,) of eq. (7): neighbouring basis functions cross near half height."""
    gaps = np.abs(np.diff(centres))
    return 0.55 * np.concatenate((gaps, gaps[-1:]))


def forcing_features(s: FloatArray, constants: DmpConstants) -> FloatArray:
    """(T, N) for phases s (T,): ψ_i(s) s / Σ_j ψ_j(s), so that γ = features @ ω · scale
    (eq. 6)."""
    c = basis_centres(constants.n_basis, constants.alpha_s)
    d = basis_widths(c)
    psi = np.exp(-((s[:, None] - c[None, :]) ** 2) / (2.0 * d[None, :] ** 2))
    total = psi.sum(axis=1, keepdims=True)
    return np.asarray(psi * s[:, None] / np.maximum(total, 1e-300), dtype=np.float64)


def forcing_scale(span: FloatArray, fixed: FloatArray | None) -> FloatArray:
    """The per-axis scale (D,) of the forcing term: g − x0 (eq. 6), or the axis' fixed scale
    where the fit gave it one (``fixed`` is NaN elsewhere, or None for pure eq. 6)."""
    span = np.asarray(span, float)
    if fixed is None:
        return span
    return np.where(np.isnan(fixed), span, fixed)


def fixed_scales(span: FloatArray, floor: float) -> FloatArray:
    """For a fit: NaN (eq. 6) where |span| ≥ ``floor``, the floor itself where smaller (all NaN
    when ``floor`` ≤ 0)."""
    span = np.asarray(span, float)
    return (
        np.where(np.abs(span) >= floor, np.nan, floor) if floor > 0 else np.full_like(span, np.nan)
    )


def minimum_jerk(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The minimum-jerk profile from 0 to 1 over τ ∈ [0, 1] (clipped outside), and its first
    two derivatives with respect to τ."""
    t = np.clip(tau, 0.0, 1.0)
    y = t**3 * (10 - 15 * t + 6 * t**2)
    yd = 30 * t**2 * (1 - t) ** 2
    ydd = 60 * t * (1 - t) * (1 - 2 * t)
    return y, yd, ydd
