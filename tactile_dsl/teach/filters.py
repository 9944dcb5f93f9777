"""Filters of sampled signals (T, D), one column per channel, centred windows, so a filtered
signal has as many rows as the signal and no lag.

- :func:`moving_average`, :func:`moving_median`: edges by reflection.
- :func:`savitzky_golay`: the value and the first two derivatives of a least-squares polynomial
  fitted over a sliding window (Savitzky & Golay, Anal. Chem. 36(8), 1964). At the edges the
  polynomial fitted to the first (last) whole window is evaluated at the edge samples, so an
  end is not differentiated one-sidedly from two noisy samples (``np.gradient`` does that, and
  turns 0.2 mm of noise at 1 kHz into ±0.3 m/s there).
- :func:`noise_sigma`: the white-noise level of a smooth signal, from its third differences.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..compiled import FloatArray

__all__ = ["moving_average", "moving_median", "noise_gain", "noise_sigma", "savitzky_golay"]


def moving_average(x: FloatArray, n: int) -> FloatArray:
    """Centred moving average over n samples, per column, edges by reflection."""
    if n <= 1:
        return x.copy()
    pad = n // 2
    xp = np.pad(x, ((pad, pad), (0, 0)), mode="reflect")
    c = np.cumsum(xp, axis=0)
    c = np.vstack((np.zeros((1, x.shape[1])), c))
    out: FloatArray = (c[n:] - c[:-n])[: len(x)] / n
    return out


def moving_median(x: FloatArray, n: int) -> FloatArray:
    """Centred moving median over n samples (odd), per column, edges by reflection."""
    n |= 1
    pad = n // 2
    xp = np.pad(x, ((pad, pad), (0, 0)), mode="reflect")
    windows = np.lib.stride_tricks.sliding_window_view(xp, n, axis=0)  # (T, 3, n)
    out: FloatArray = np.median(windows, axis=2)
    return out


@functools.cache
def _sg_operator(n: int, order: int) -> FloatArray:
    """(order + 1, n, n): operator[d] maps a window's n samples to the d-th derivative (per
    sample step) of their least-squares polynomial at each of the n positions (read-only)."""
    pos = np.arange(n, dtype=float) - (n - 1) / 2.0
    vander = pos[:, None] ** np.arange(order + 1)[None, :]  # (n, order + 1)
    coeffs = np.linalg.pinv(vander)  # (order + 1, n): samples -> polynomial coefficients
    out = np.zeros((order + 1, n, n))
    for d in range(order + 1):
        # d-th derivative of Σ c_k p^k at the positions: Σ_k c_k k!/(k−d)! p^(k−d)
        deriv = np.zeros((n, order + 1))
        for k in range(d, order + 1):
            deriv[:, k] = math.factorial(k) / math.factorial(k - d) * pos ** (k - d)
        out[d] = deriv @ coeffs
    out.flags.writeable = False
    return out


def savitzky_golay(
    x: FloatArray, n: int, dt: float, order: int = 3
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The smoothed signal, its first and second time derivatives (each shaped like ``x``,
    (T, D) or (T,)) of samples ``dt`` [s] apart, from a polynomial of ``order`` (≥ 2) fitted
    over ``n`` samples (odd; made odd, and at most T); T must be at least order + 1."""
    arr = np.asarray(x, dtype=float)
    flat = arr.ndim == 1
    y = arr[:, None] if flat else arr
    t = len(y)
    n = min(n | 1, t if t % 2 else t - 1)
    order = min(order, n - 1)
    if order < 2 or t < order + 1:
        raise ValueError(f"{t} samples cannot be smoothed to a second derivative")
    op = _sg_operator(n, order)
    half = n // 2
    outs = []
    for d in range(3):
        centre = op[d][half]  # the window's middle row: a convolution
        windows = np.lib.stride_tricks.sliding_window_view(y, n, axis=0)  # (T − n + 1, D, n)
        mid = windows @ centre  # (T − n + 1, D)
        head = op[d][:half] @ y[:n]  # the first window's polynomial at its first half
        tail = op[d][half + 1 :] @ y[t - n :]
        out = np.vstack((head, mid, tail)) / dt**d
        outs.append(out[:, 0] if flat else out)
    return outs[0], outs[1], outs[2]


def noise_gain(n: int, deriv: int, dt: float, order: int = 3) -> float:
    """The standard deviation of :func:`savitzky_golay`'s ``deriv``-th output (at a window's
    centre) for white noise of unit σ on its input: σ times this is what noise alone leaves
    [1/s^deriv]."""
    n |= 1
    op = _sg_operator(n, min(order, n - 1))
    return float(np.linalg.norm(op[deriv][n // 2])) / dt**deriv


def noise_sigma(x: FloatArray) -> float:
    """The standard deviation of white noise on a signal (T, D) or (T,) that is smooth at its
    sampling rate, estimated robustly from its third differences (which cancel the signal's
    quadratic part; white noise of σ gives differences of σ √20), largest over the columns."""
    arr = np.asarray(x, dtype=float)
    y = arr[:, None] if arr.ndim == 1 else arr
    if len(y) < 8:
        return 0.0
    d3 = np.diff(y, n=3, axis=0)
    mad = np.median(np.abs(d3 - np.median(d3, axis=0)), axis=0)
    return float(np.max(1.4826 * mad / math.sqrt(20.0)))
