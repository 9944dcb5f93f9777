"""Quaternion and rotation algebra: the one place for it in the package.

Quaternions are (w, x, y, z), unit norm unless a function says otherwise, composed by the
Hamilton product; q and −q are the same rotation. A rotation vector r = axis · angle [rad]
maps to the quaternion exp(r / 2), and 2 log q maps back (the short way round).

Three families:

- one quaternion as a (4,) array, in float arithmetic: :func:`quat_product`,
  :func:`quat_conjugate`, :func:`quat_rotation_vector`, :func:`quat_to_matrix`,
  :func:`quat_from_axis_angle`, :func:`quat_from_matrix`, :func:`quat_angle`;
- many quaternions as (..., 4) arrays, vectorised: :func:`quat_mul`, :func:`quat_conj`,
  :func:`quat_log`, :func:`quat_exp`, :func:`quat_sign_continuous`, :func:`quat_slerp`,
  and the 4×4 product matrices for tables;
- float-tuple kernels for loops run once per table row: :func:`rotation_error`,
  :func:`quat_turn`.

pinocchio's SO(3) exp/log (``pin.exp3``, ``pin.log3``) serve where the code holds rotation
matrices (the controller's orientation error, the inverse kinematics) and are used there. The
quaternion functions here stay in numpy and plain floats: the tables are vectorised over rows
(pinocchio works on one element per call); on one quaternion, ``pin.log3`` rounds differently
in the last bits from :func:`quat_rotation_vector`, whose numerics the recordings are made
with; and the language front end imports this module without loading pinocchio or MuJoCo.
"""

from __future__ import annotations

import math
from typing import TypeAlias

import numpy as np
import numpy.typing as npt

__all__ = [
    "QUAT_ROTATION_QUADRATIC",
    "Quat",
    "Vec3",
    "quat_angle",
    "quat_conj",
    "quat_conjugate",
    "quat_exp",
    "quat_exp_one",
    "quat_from_axis_angle",
    "quat_from_matrix",
    "quat_left_matrix",
    "quat_log",
    "quat_mul",
    "quat_product",
    "quat_right_matrix",
    "quat_rotation_vector",
    "quat_sign_continuous",
    "quat_slerp",
    "quat_times",
    "quat_to_matrix",
    "quat_turn",
    "rotation_error",
]

FloatArray: TypeAlias = npt.NDArray[np.float64]
Quat: TypeAlias = tuple[float, float, float, float]  # (w, x, y, z)
Vec3: TypeAlias = tuple[float, float, float]

# --------------------------------------------------------------------------- one quaternion


def quat_to_matrix(q: FloatArray) -> FloatArray:
    """The rotation matrix (3, 3) of a unit quaternion (4,)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_from_matrix(rotation: FloatArray, out: FloatArray | None = None) -> FloatArray:
    """The unit quaternion (4,) of a rotation matrix (3, 3) (or its 9 entries, row-major),
    written into ``out`` when given. MuJoCo's ``mju_mat2Quat``: the numerics of the run loop's
    measured orientation, so a pose converted here equals the one the loop records."""
    import mujoco  # here, not at the top: the language front end imports this module

    q = np.zeros(4) if out is None else out
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rotation, dtype=float).reshape(-1))
    return q


def quat_from_axis_angle(axis: FloatArray, angle: float) -> FloatArray:
    """exp(angle · axis / 2) (4,): the rotation by ``angle`` [rad] about the unit ``axis`` (3,)
    (the axis is used as given, not normalised)."""
    half = 0.5 * angle
    return np.concatenate(([math.cos(half)], math.sin(half) * axis))


def quat_product(a: FloatArray, b: FloatArray) -> FloatArray:
    """The Hamilton product a ∗ b of two quaternions (4,)."""
    # float arithmetic: on one quaternion numpy's per-call overhead outweighs quat_mul's work
    aw, ax, ay, az = (float(v) for v in a)
    bw, bx, by, bz = (float(v) for v in b)
    return np.array(quat_times((aw, ax, ay, az), (bw, bx, by, bz)))


def quat_conjugate(q: FloatArray) -> FloatArray:
    """q̄ of a quaternion (4,): the inverse rotation of a unit quaternion."""
    return np.array((float(q[0]), -float(q[1]), -float(q[2]), -float(q[3])))


def quat_rotation_vector(q: FloatArray) -> FloatArray:
    """2 log q of a unit quaternion (4,): its rotation vector (3,) [rad], the short way round."""
    w, x, y, z = (float(v) for v in q)
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    k = 2.0 * math.atan2(n, w) / n if n > 1e-12 else 2.0
    return np.array((k * x, k * y, k * z))


def quat_angle(a: FloatArray, b: FloatArray) -> float:
    """The angle [rad] of the rotation between two unit quaternions (4,): 2 acos |⟨a, b⟩|, in
    [0, π]."""
    # float arithmetic: an arrived condition asks this every control step
    aw, ax, ay, az = a.tolist()
    bw, bx, by, bz = b.tolist()
    dot = abs(aw * bw + ax * bx + ay * by + az * bz)
    return 2.0 * math.acos(min(dot, 1.0))


# --------------------------------------------------------------------------- many quaternions


def quat_mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """The Hamilton product a ∗ b of (..., 4) arrays (broadcast)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        axis=-1,
    )


def quat_conj(q: FloatArray) -> FloatArray:
    """q̄ of (..., 4) quaternions."""
    out: FloatArray = np.asarray(q, float) * np.array([1.0, -1.0, -1.0, -1.0])
    return out


def quat_log(q: FloatArray) -> FloatArray:
    """log of unit quaternions (..., 4) -> (..., 3): half the rotation vector [rad], the short
    way round (q and −q give the same result)."""
    q = np.asarray(q, float)
    q = np.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = np.arctan2(n, q[..., :1])
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(n > 1e-12, angle / np.where(n > 1e-12, n, 1.0), 1.0)
    return np.asarray(v * k, dtype=np.float64)


def quat_exp(r: FloatArray) -> FloatArray:
    """exp of (..., 3) vectors -> (..., 4) unit quaternions; exp(ω dt / 2) turns by ω dt."""
    r = np.asarray(r, float)
    n = np.linalg.norm(r, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(n > 1e-12, np.sin(n) / np.where(n > 1e-12, n, 1.0), 1.0)
    return np.concatenate((np.cos(n), r * k), axis=-1)


def quat_sign_continuous(q: FloatArray) -> FloatArray:
    """Quaternions (T, 4) normalised, the sign of each chosen to follow the previous one
    (⟨q_i, q_i−1⟩ ≥ 0; q and −q are one rotation), the first kept as it is."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    flips = np.where(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0.0, -1.0, 1.0)
    sign = np.concatenate(([1.0], np.cumprod(flips)))
    out: FloatArray = q * sign[:, None]
    return out


def quat_slerp(x: FloatArray, xp: FloatArray, q: FloatArray) -> FloatArray:
    """Unit quaternions ``q`` (sign-continuous, sampled at increasing ``xp``) interpolated at ``x``
    (within [xp[0], xp[-1]]) by slerp between the two neighbouring samples."""
    j = np.clip(np.searchsorted(xp, x, side="right") - 1, 0, len(xp) - 2)
    u = np.clip((x - xp[j]) / (xp[j + 1] - xp[j]), 0.0, 1.0)[:, None]
    q0, q1 = q[j], q[j + 1]
    cos = np.clip(np.einsum("ij,ij->i", q0, q1), -1.0, 1.0)[:, None]
    angle = np.arccos(cos)
    sin = np.sin(angle)
    near = sin < 1e-9  # the same orientation: slerp is lerp
    safe = np.where(near, 1.0, sin)
    w0 = np.where(near, 1.0 - u, np.sin((1.0 - u) * angle) / safe)
    w1 = np.where(near, u, np.sin(u * angle) / safe)
    out: FloatArray = w0 * q0 + w1 * q1
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out


def quat_left_matrix(a: FloatArray | Quat) -> FloatArray:
    """L(a) (4, 4): L(a) p = a ∗ p for any quaternion p (4,)."""
    w, x, y, z = (float(v) for v in a)
    return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])


def quat_right_matrix(b: FloatArray | Quat) -> FloatArray:
    """R(b) (4, 4): R(b) p = p ∗ b for any quaternion p (4,)."""
    w, x, y, z = (float(v) for v in b)
    return np.array([[w, -x, -y, -z], [x, w, z, -y], [y, -z, w, x], [z, y, -x, w]])


def _rotation_quadratic() -> FloatArray:
    out = np.zeros((3, 3, 4, 4))
    w, x, y, z = range(4)
    terms = {
        (0, 0): ((1, w, w), (1, x, x), (-1, y, y), (-1, z, z)),
        (0, 1): ((2, x, y), (-2, w, z)),
        (0, 2): ((2, x, z), (2, w, y)),
        (1, 0): ((2, x, y), (2, w, z)),
        (1, 1): ((1, w, w), (-1, x, x), (1, y, y), (-1, z, z)),
        (1, 2): ((2, y, z), (-2, w, x)),
        (2, 0): ((2, x, z), (-2, w, y)),
        (2, 1): ((2, y, z), (2, w, x)),
        (2, 2): ((1, w, w), (-1, x, x), (-1, y, y), (1, z, z)),
    }
    for (i, j), products in terms.items():
        for c, k, m in products:
            out[i, j, k, m] += c
    out.flags.writeable = False
    return out


QUAT_ROTATION_QUADRATIC = _rotation_quadratic()
"""Q (3, 3, 4, 4), read-only: the rotation matrix of a unit quaternion q is R_ij = qᵀ Q_ij q."""

# --------------------------------------------------------------------------- per-row kernels
# Float tuples, no numpy: these run once per integrated table row, where numpy's per-call
# overhead on a single quaternion dominates the arithmetic.


def rotation_error(g: Quat, q: Quat) -> Vec3:
    """2 log(g ∗ q̄) [rad]: the rotation vector from q to g, the short way round."""
    gw, gx, gy, gz = g
    qw, qx, qy, qz = q
    rw = gw * qw + gx * qx + gy * qy + gz * qz
    rx = -gw * qx + gx * qw - gy * qz + gz * qy
    ry = -gw * qy + gx * qz + gy * qw - gz * qx
    rz = -gw * qz - gx * qy + gy * qx + gz * qw
    if rw < 0.0:
        rw, rx, ry, rz = -rw, -rx, -ry, -rz
    nv = math.sqrt(rx * rx + ry * ry + rz * rz)
    c = 2.0 * math.atan2(nv, rw) / nv if nv > 1e-12 else 2.0
    return c * rx, c * ry, c * rz


def quat_times(a: Quat, b: Quat) -> Quat:
    """The Hamilton product a ∗ b (:func:`quat_product` on tuples)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_exp_one(v: Vec3) -> Quat:
    """exp of one vector (3,) -> a unit quaternion (:func:`quat_exp` on a tuple)."""
    x, y, z = v
    n = math.sqrt(x * x + y * y + z * z)
    k = math.sin(n) / n if n > 1e-12 else 1.0
    return math.cos(n), x * k, y * k, z * k


def quat_turn(q: Quat, h: float, v: Vec3) -> Quat:
    """exp(h v) ∗ q (h v: half the rotation vector [rad] applied to q, world axes)."""
    return quat_times(quat_exp_one((h * v[0], h * v[1], h * v[2])), q)
