"""The D-dimensional discrete DMP, eqs. (3)–(7) of the seed, and its unit rollout.

Transformation system, eqs. (3)–(4): λ ż = α_z (β_z (g − x) − z) + γ(s), λ ẋ = z, with the
phase s and forcing γ of :mod:`tactile_dsl.motion.basis`; x, g, x0 in [m] (any unit for a
scalar DMP), λ the duration [s].

Linearity makes look-ups cheap: with A(t) the unforced unit step response and B(t) the response
to the forcing alone (zero goal), x(t) = x0 + (g − x0) A(t) + scale ∘ B(t), scale the forcing
scale per axis (g − x0 on eq. 6 axes); :func:`unit_rollout` computes ξ = A + B and A once per
primitive, integrated by compiled code (``native_dmp.cpp``; the tests hold it to a plain Python
transcription).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..panda_limits import CONTROL_PERIOD_S
from . import native_dmp
from .basis import (
    DEFAULT_CONSTANTS,
    DmpConstants,
    DmpRollout,
    FloatArray,
    Integration,
    basis_centres,
    basis_widths,
    forcing_scale,
)
from .fit import fit_weights, minimum_jerk_weights

__all__ = ["PositionDmp", "UnitRollout", "unit_rollout"]


@dataclass(frozen=True, slots=True)
class UnitRollout:
    """ξ(t), ξ̇(t), ξ̈(t) of a DMP from 0 to 1 (per degree of freedom), sampled every ``dt``;
    row k is time k·dt. Arrays are read-only and C-contiguous."""

    dt: float  # [s]
    duration: float  # λ [s]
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
        """x − x0, ẋ, ẍ (each (T, D)) for x0 + span A + scale B (span, scale: (D,))."""
        y = self.a * span + self.b * scale
        yd = self.ad * span + self.bd * scale
        ydd = self.add * span + self.bdd * scale
        return y, yd, ydd


def unit_rollout(
    weights: FloatArray,
    duration: float,
    constants: DmpConstants,
    dt: float = CONTROL_PERIOD_S,
    integration: Integration = "euler",
    settle: float = 0.5,
) -> UnitRollout:
    """Integrate eqs. (3)–(5) from x0 = 0 to g = 1 for ``weights`` (D, N) or (N,), with time
    step ``dt`` [s], for ``duration`` λ [s] plus ``settle``·λ, over which the DMP converges onto
    its goal: round(λ (1 + settle) / dt) + 1 rows. ξ̈ is np.gradient of ξ̇."""
    w = np.atleast_2d(np.asarray(weights, float))
    w = np.ascontiguousarray(np.vstack((w, np.zeros((1, w.shape[1])))))  # last row: A(t)
    c = basis_centres(constants.n_basis, constants.alpha_s)
    d = basis_widths(c)
    n = round(duration * (1.0 + settle) / dt) + 1
    ys = np.zeros((n, w.shape[0]))
    zs = np.zeros_like(ys)
    native_dmp.unit_rollout(
        w,
        np.ascontiguousarray(c, float),
        np.ascontiguousarray(d, float),
        constants.alpha_z,
        constants.beta_z,
        constants.alpha_s,
        dt,
        duration,
        integration != "euler",
        ys,
        zs,
    )
    yd = zs / duration
    ydd = np.gradient(yd, dt, axis=0)
    parts = (ys[:, :-1], yd[:, :-1], ydd[:, :-1], ys[:, -1:], yd[:, -1:], ydd[:, -1:])
    parts += tuple(p - a for p, a in zip(parts[:3], parts[3:], strict=True))
    out = tuple(np.ascontiguousarray(p) for p in parts)
    for a in out:
        a.flags.writeable = False
    return UnitRollout(dt, duration, *out)


class PositionDmp:
    """A D-dimensional discrete DMP (eqs. 3–7); D = 3 for a position, 1 for a scalar.

    ``weights`` (D, N); ``duration`` λ > 0 [s]; ``fixed_scale`` (D,) from a fit (NaN: eq. 6),
    or None for eq. 6 on every axis.
    """

    def __init__(
        self,
        weights: FloatArray,
        duration: float,
        constants: DmpConstants = DEFAULT_CONSTANTS,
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
        cls, t: FloatArray, x: FloatArray, constants: DmpConstants = DEFAULT_CONSTANTS
    ) -> PositionDmp:
        """Least-squares fit to a demonstration x (T, D) at times t (T,) [s]; λ is its
        duration."""
        w, lam, fixed = fit_weights(t, x, constants)
        return cls(w, lam, constants, fixed)

    @classmethod
    def minimum_jerk(
        cls, dim: int, duration: float, constants: DmpConstants = DEFAULT_CONSTANTS
    ) -> PositionDmp:
        """A DMP of ``dim`` axes that follows the minimum-jerk profile over ``duration`` [s]."""
        return cls(np.tile(minimum_jerk_weights(constants), (dim, 1)), duration, constants)

    def unit(
        self, dt: float = CONTROL_PERIOD_S, integration: Integration = "euler", settle: float = 0.5
    ) -> UnitRollout:
        """The unit rollout of these weights (:func:`unit_rollout`)."""
        return unit_rollout(self.weights, self.duration, self.constants, dt, integration, settle)

    def rollout(
        self,
        x0: FloatArray,
        g: FloatArray,
        dt: float = CONTROL_PERIOD_S,
        integration: Integration = "euler",
        settle: float = 0.5,
    ) -> DmpRollout:
        """The motion from x0 to g (D,), sampled every ``dt`` [s] for λ (1 + settle)."""
        u = self.unit(dt, integration, settle)
        span = np.asarray(g, float) - np.asarray(x0, float)
        y, yd, ydd = u.scaled(span, forcing_scale(span, self.fixed_scale))
        return DmpRollout(dt, np.asarray(x0, float) + y, yd, ydd)
