"""Moving-window filters of sampled signals (T, D), one column per channel, centred windows,
edges by reflection, so a filtered signal has as many rows as the signal and no lag."""

from __future__ import annotations

import numpy as np

from ..compiled import FloatArray

__all__ = ["moving_average", "moving_median"]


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
