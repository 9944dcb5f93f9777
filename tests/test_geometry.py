"""Quaternion algebra: the single-quaternion, vectorised and per-row versions agree, and the
conversions invert each other."""

from __future__ import annotations

import math

import numpy as np

from tactile_dsl.geometry import (
    QUAT_ROTATION_QUADRATIC,
    quat_angle,
    quat_conj,
    quat_conjugate,
    quat_exp,
    quat_from_axis_angle,
    quat_from_matrix,
    quat_left_matrix,
    quat_log,
    quat_mul,
    quat_product,
    quat_right_matrix,
    quat_rotation_vector,
    quat_sign_continuous,
    quat_slerp,
    quat_times,
    quat_to_matrix,
    quat_turn,
    rotation_error,
)

RNG = np.random.default_rng(7)


def _unit(n: int) -> np.ndarray:
    q = RNG.normal(size=(n, 4))
    return np.asarray(q / np.linalg.norm(q, axis=1, keepdims=True))


def test_single_and_vectorised_products_agree() -> None:
    a, b = _unit(50), _unit(50)
    many = quat_mul(a, b)
    for i in range(50):
        np.testing.assert_allclose(quat_product(a[i], b[i]), many[i], atol=1e-15)
        np.testing.assert_array_equal(quat_conjugate(a[i]), quat_conj(a[i]))
        np.testing.assert_allclose(quat_left_matrix(a[i]) @ b[i], many[i], atol=1e-15)
        np.testing.assert_allclose(quat_right_matrix(b[i]) @ a[i], many[i], atol=1e-15)


def test_exp_log_and_rotation_vector() -> None:
    r = RNG.uniform(-1.5, 1.5, size=(50, 3))  # |r| < π: log is exp's inverse
    q = quat_exp(0.5 * r)
    np.testing.assert_allclose(2.0 * quat_log(q), r, atol=1e-12)
    np.testing.assert_allclose(2.0 * quat_log(-q), r, atol=1e-12)  # q and −q: one rotation
    for i in range(50):
        np.testing.assert_allclose(quat_rotation_vector(q[i]), r[i], atol=1e-12)


def test_axis_angle_matrix_and_angle() -> None:
    axis = np.array([1.0, -2.0, 0.5]) / math.sqrt(5.25)
    q = quat_from_axis_angle(axis, 0.8)
    np.testing.assert_array_equal(q, np.concatenate(([math.cos(0.4)], math.sin(0.4) * axis)))
    np.testing.assert_allclose(quat_rotation_vector(q), 0.8 * axis, atol=1e-15)
    for p in _unit(50):
        m = quat_to_matrix(p)
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-14)
        quadratic = np.einsum("k,ijkl,l->ij", p, QUAT_ROTATION_QUADRATIC, p)
        np.testing.assert_allclose(quadratic, m, atol=1e-15)
        back = quat_from_matrix(m)
        assert abs(abs(float(back @ p)) - 1.0) < 1e-12
        assert quat_angle(back, p) < 1e-6
    a, b = _unit(2)
    turn = quat_product(b, quat_conjugate(a))
    angle = float(np.linalg.norm(quat_rotation_vector(turn)))
    assert abs(quat_angle(a, b) - angle) < 1e-7  # acos loses digits near 1


def test_per_row_kernels_match_the_vectorised_algebra() -> None:
    g, q = _unit(2)
    err = rotation_error(tuple(g), tuple(q))
    np.testing.assert_allclose(err, 2.0 * quat_log(quat_mul(g, quat_conj(q))), atol=1e-14)
    v = (0.3, -0.2, 0.5)
    turned = quat_turn(tuple(q), 0.01, v)
    np.testing.assert_allclose(turned, quat_mul(quat_exp(0.01 * np.array(v)), q), atol=1e-15)


def test_sign_continuity_and_slerp() -> None:
    q = quat_exp(np.linspace(0.0, 1.0, 20)[:, None] * np.array([[0.0, 0.0, 1.2]]))
    flipped = q * np.where(np.arange(20) % 3 == 0, -1.0, 1.0)[:, None]
    np.testing.assert_allclose(quat_sign_continuous(flipped), flipped[0, 0] * q, atol=1e-15)
    t = np.arange(20.0)
    mid = quat_slerp(t[:-1] + 0.5, t, q)
    np.testing.assert_allclose(np.linalg.norm(mid, axis=1), 1.0, atol=1e-15)
    expected = quat_exp((np.arange(19) + 0.5)[:, None] / 19.0 * np.array([[0.0, 0.0, 1.2]]))
    np.testing.assert_allclose(mid, expected, atol=1e-12)


def test_the_tuple_product_is_the_array_product_and_the_matrices_take_tuples() -> None:
    """``quat_times`` (float tuples, for an activation inside its cycle) gives exactly what
    ``quat_product`` gives; L(a) and R(b) read a tuple as they read an array (L(a) b is the
    product, to the rounding of a matrix product)."""
    for a, b in zip(_unit(50), _unit(50), strict=True):
        ta = (float(a[0]), float(a[1]), float(a[2]), float(a[3]))
        tb = (float(b[0]), float(b[1]), float(b[2]), float(b[3]))
        np.testing.assert_array_equal(np.array(quat_times(ta, tb)), quat_product(a, b))
        np.testing.assert_allclose(quat_left_matrix(ta) @ b, quat_product(a, b), atol=1e-15)
        np.testing.assert_array_equal(quat_right_matrix(tb), quat_right_matrix(b))
