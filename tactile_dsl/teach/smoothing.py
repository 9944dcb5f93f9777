"""A demonstration's motion smoothed before anything is read from it: the tool tip's position,
velocity and orientation through a Savitzky–Golay filter (:func:`~.filters.savitzky_golay`, a
cubic over ``window`` seconds), and the noise the filter leaves.

Why Savitzky–Golay: it keeps a hand's motion (a cubic follows a change of speed within the
window without the lag or flattening of a moving average of the same length) and gives the
velocity of the same polynomial, evaluated at the ends from a whole window rather than from
two samples. The DMP fit itself takes no derivative
(:func:`~tactile_dsl.motion.rollout_fit.fit_rollout`
regresses positions); the velocities serve where the demonstration comes to rest and how fast
it met the workpiece.

The default window, 0.1 s, is short against the motions taught (a primitive lasts 0.1 s or
more, an operator changes speed over a few tenths of a second) and leaves 0.2 mm of white noise
at 1 kHz at about 0.03 mm; ``--smooth`` sets another for a noisier recording.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..compiled import FloatArray
from ..geometry import quat_conj, quat_mul, quat_sign_continuous
from .demonstration import Demonstration, DemonstrationError
from .filters import noise_gain, noise_sigma, savitzky_golay

__all__ = ["DEFAULT_WINDOW_S", "STILL_SPEED", "Smoothed", "smooth"]

DEFAULT_WINDOW_S = 0.1  # [s] (see the module docstring)
STILL_SPEED = 1e-3  # the tool counts as still below this speed [m/s] (at least)
MAX_WINDOW_S = 2.0  # [s]: a longer window would smooth away the motion itself


@dataclass(frozen=True)
class Smoothed:
    """The smoothed motion of a demonstration, sample for sample."""

    window_s: float  # the filter's window [s]
    position: FloatArray  # (N, 3) [m]
    velocity: FloatArray  # (N, 3) [m/s]
    quaternion: FloatArray  # (N, 4) unit, sign-continuous (w, x, y, z)
    angular_velocity: FloatArray  # (N, 3) [rad/s], in the task frame
    position_noise_m: float  # the raw position's white-noise σ, estimated [m]
    speed_noise: float  # σ of the smoothed speed that noise alone leaves [m/s]

    @property
    def speed(self) -> FloatArray:
        out: FloatArray = np.linalg.norm(self.velocity, axis=1)
        return out

    @property
    def still_speed(self) -> float:
        """Below this speed the tool is at rest [m/s]: STILL_SPEED, or three times what the
        position's noise alone leaves, if more."""
        return max(STILL_SPEED, 3.0 * self.speed_noise)

    @property
    def turn_rate(self) -> FloatArray:
        out: FloatArray = np.linalg.norm(self.angular_velocity, axis=1)
        return out


def smooth(demo: Demonstration, window_s: float = DEFAULT_WINDOW_S) -> Smoothed:
    """``demo``'s motion through a cubic Savitzky–Golay filter over ``window_s`` [s]."""
    if not (math.isfinite(window_s) and 0.0 < window_s <= MAX_WINDOW_S):
        raise DemonstrationError(
            f"the smoothing window must lie in (0, {MAX_WINDOW_S:g}] s, not {window_s:g} s"
        )
    dt = demo.dt
    n = max(5, round(window_s / dt)) | 1
    if n > len(demo.t):
        raise DemonstrationError(
            f"{demo.source}: {demo.duration:.3f} s long, shorter than the smoothing window "
            f"({window_s:g} s)"
        )
    pos, vel, _ = savitzky_golay(demo.position, n, dt)
    q_raw = quat_sign_continuous(demo.quaternion)
    q_s, q_d, _ = savitzky_golay(q_raw, n, dt)
    q = q_s / np.linalg.norm(q_s, axis=1, keepdims=True)
    # ω = 2 q̇ ∗ q̄ (world/task frame), of the smoothed quaternion
    omega = 2.0 * quat_mul(q_d, quat_conj(q))[:, 1:]
    sigma = noise_sigma(demo.position)
    # a speed (the norm of three axes) that noise alone leaves is about √3 times one axis' σ
    speed_noise = math.sqrt(3.0) * sigma * noise_gain(n, 1, dt)
    return Smoothed(window_s, pos, vel, q, omega, sigma, speed_noise)
