"""Small geometry shared by the robot model and the motion tables. Quaternions are (w, x, y, z)."""

from __future__ import annotations

import numpy as np

from .compiled import FloatArray

__all__ = ["quat_to_matrix"]


def quat_to_matrix(q: FloatArray) -> FloatArray:
    """The rotation matrix (3, 3) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
