"""DMP weights whose rollout reproduces recorded motions (eqs. 3–7), fitted without
differentiating them.

The transformation system (eqs. 3–4) is linear in the weights: x(t) = x0 + (g − x0) A(t) +
scale ∘ Σ_i ω_i B_i(t), with A the unforced unit step response and B_i the response to basis i
alone (:func:`~tactile_dsl.motion.position_dmp.unit_rollout`, integrated as the controller
integrates it), so the positions themselves are regressed on the B_i by ridge-regularised least
squares: no derivative is taken, noise is averaged instead of amplified, and the samples after
λ (the goal, held) make the rollout come to rest at g. Several motions are time-aligned by
phase, t/λ_k, each weighted equally. For an orientation, the motion is −2 log(g ∗ q̄(t))
towards 0 (Ude's error, whose dynamics are the position DMP's exactly for a rotation about one
axis; the reproduction's error of a quaternion rollout says how well it holds otherwise).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .basis import DmpConstants, FloatArray, fixed_scales, forcing_scale
from .position_dmp import unit_rollout

__all__ = ["ROLLOUT_RIDGE", "ROLLOUT_SAMPLES", "ROLLOUT_SETTLE", "RolloutFit", "fit_rollout"]

ROLLOUT_RIDGE = 1e-4  # the regulariser, relative to the mean diagonal of the normal equations
ROLLOUT_SAMPLES = 1000  # phase samples of each motion over its λ
ROLLOUT_SETTLE = 0.5  # ... and the goal held over this share of λ after it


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
