"""Small geometry shared by the robot model and the motion tables. Quaternions are (w, x, y, z).

The single-quaternion functions work on plain floats: on one quaternion they are several times
faster than the vectorised ones of :mod:`tactile_dsl.motion.dmp`, which matters where a primitive
starts inside the control loop.
"""

from __future__ import annotations

import math

import numpy as np

from .compiled import FloatArray

__all__ = ["quat_conjugate", "quat_product", "quat_rotation_vector", "quat_to_matrix"]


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


def quat_product(a: FloatArray, b: FloatArray) -> FloatArray:
    """The Hamilton product a ∗ b of two quaternions (4,)."""
    aw, ax, ay, az = (float(v) for v in a)
    bw, bx, by, bz = (float(v) for v in b)
    return np.array(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        )
    )


def quat_conjugate(q: FloatArray) -> FloatArray:
    """q̄ of a quaternion (4,): the inverse rotation of a unit quaternion."""
    return np.array((float(q[0]), -float(q[1]), -float(q[2]), -float(q[3])))


def quat_rotation_vector(q: FloatArray) -> FloatArray:
    """2 log q of a unit quaternion (4,): its rotation vector [rad], the short way round."""
    w, x, y, z = (float(v) for v in q)
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    k = 2.0 * math.atan2(n, w) / n if n > 1e-12 else 2.0
    return np.array((k * x, k * y, k * z))
