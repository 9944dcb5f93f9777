"""A demonstrated motion that ends moving, carried on to rest (a DMP comes to rest at its goal,
so a segment fitted as one must end there: fitted as it was, the late weights grow to make
the final speed and the rollout overshoots after λ).

The extension is the quintic from the end's position and velocity, at zero acceleration, to
rest at zero acceleration: x(u) = x_e + v_e T (p(u)/2 + q(u)), u = t / T, with
p = 10u³ − 15u⁴ + 6u⁵ (the minimum-jerk step) and q = u − 6u³ + 8u⁴ − 3u⁵ (the unit initial
velocity). Its speed, |v_e| (1 − u)² (1 + 2u), falls monotonically to zero; it travels v_e T/2,
straight on along the end's direction of motion, and decelerates at most 1.5 |v_e| / T.
"""

from __future__ import annotations

import numpy as np

from ..compiled import FloatArray

__all__ = ["BRAKE_DECELERATION", "brake", "brake_time"]

BRAKE_DECELERATION = 0.1  # [m/s²]: a motion that ends moving is brought to rest at most this


def brake_time(speed: float, deceleration: float = BRAKE_DECELERATION) -> float:
    """T [s] of the extension that stops ``speed`` [m/s] at a peak ``deceleration``."""
    return 1.5 * speed / deceleration


def brake(end: FloatArray, velocity: FloatArray, duration: float, dt: float) -> FloatArray:
    """Positions (K, D) every ``dt`` after ``end`` (D,), moving at ``velocity`` (D,), to rest
    ``duration`` [s] later (its last row), K = round(duration / dt) ≥ 1."""
    k = max(1, round(duration / dt))
    u = np.arange(1, k + 1, dtype=float) / k
    p = 10 * u**3 - 15 * u**4 + 6 * u**5
    q = u - 6 * u**3 + 8 * u**4 - 3 * u**5
    out: FloatArray = end[None, :] + (k * dt) * velocity[None, :] * (p / 2 + q)[:, None]
    return out
