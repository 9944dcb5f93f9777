"""The loop's compiled per-cycle arithmetic against a plain Python transcription of it (the
arithmetic the loop did in Python before it was compiled): the contact force's statistics, the
guards' counts and verdicts, the tip in the task frame, the motion's envelope and the recording
row, over random cycles with contact, excursions beyond the force limit and the workspace, and
non-finite samples; to 1e-12 relative (the row's rotations may round differently from numpy's
products), the counts exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tactile_dsl.geometry import quat_to_matrix
from tactile_dsl.recording import BASE_COLUMNS
from tactile_dsl.run import native_cycle as nc

CONTACT_N = 0.5
OVER_STEPS = 5


class PythonCycle:
    """The reference: the loop's Python arithmetic, line for line."""

    def __init__(
        self,
        tp: np.ndarray,
        q_task: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        limit: float,
        q0: np.ndarray,
    ) -> None:
        self.tp, self.rt, self.lo, self.hi, self.limit = tp, quat_to_matrix(q_task), lo, hi, limit
        w, x, y, z = (float(c) for c in q_task)
        self.conj = (w, -x, -y, -z)
        self.max_force = self.sum_contact = self.sum_apply = self.sq_apply = 0.0
        self.n_contact = self.n_apply = self.over = self.n_over = 0
        self.q_lo, self.q_hi = q0.copy(), q0.copy()
        self.dq_max, self.tau_ext_max = np.zeros(7), np.zeros(7)
        self.moment_max, self.speed = 0.0, [0.0, 0.0]
        self.local = np.zeros(3)
        self.force = 0.0

    def pre(self, wrench: np.ndarray) -> float:
        force = math.sqrt(wrench[0] ** 2 + wrench[1] ** 2 + wrench[2] ** 2)
        self.max_force = max(self.max_force, force)
        if force > CONTACT_N:
            self.n_contact += 1
            self.sum_contact += force
        self.force = force
        return force

    def guard(self, applying: bool, x: np.ndarray) -> int:
        force = self.force
        if applying:
            self.n_apply += 1
            self.sum_apply += force
            self.sq_apply += force * force
        np.dot(x - self.tp, self.rt, out=self.local)
        if force > self.limit:
            self.over += 1
            self.n_over += 1
        else:
            self.over = 0
        if self.over >= OVER_STEPS:
            return nc.GUARD_FORCE
        (l0, l1, l2), (a0, a1, a2), (b0, b1, b2) = self.local.tolist(), self.lo, self.hi
        if not (a0 <= l0 <= b0 and a1 <= l1 <= b1 and a2 <= l2 <= b2):
            return nc.GUARD_WORKSPACE
        return nc.GUARD_OK

    def post(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        wrench: np.ndarray,
        J: np.ndarray,
        twist: np.ndarray,
        fd: np.ndarray,
    ) -> float:
        fd_norm = math.sqrt(fd[0] * fd[0] + fd[1] * fd[1] + fd[2] * fd[2])
        np.minimum(self.q_lo, q, out=self.q_lo)
        np.maximum(self.q_hi, q, out=self.q_hi)
        np.maximum(self.dq_max, np.abs(dq), out=self.dq_max)
        np.maximum(self.tau_ext_max, np.abs(wrench @ J), out=self.tau_ext_max)
        m0, m1, m2 = wrench[3], wrench[4], wrench[5]
        self.moment_max = max(self.moment_max, math.sqrt(m0 * m0 + m1 * m1 + m2 * m2))
        v0, v1, v2, w0, w1, w2 = twist.tolist()
        self.speed[0] = max(self.speed[0], math.sqrt(v0 * v0 + v1 * v1 + v2 * v2))
        self.speed[1] = max(self.speed[1], math.sqrt(w0 * w0 + w1 * w1 + w2 * w2))
        return fd_norm

    def row(
        self,
        t: float,
        quat: np.ndarray,
        twist: np.ndarray,
        wrench: np.ndarray,
        fd: np.ndarray,
        x_d: np.ndarray,
        tau: np.ndarray,
        index: int,
        mu: float,
        rho: float,
    ) -> np.ndarray:
        w0, x0, y0, z0 = self.conj
        w1, x1, y1, z1 = quat.tolist()
        vectors = np.concatenate([twist, wrench, fd, x_d - self.tp]).reshape(7, 3)
        return np.concatenate(
            [
                [t, *self.local],
                [
                    w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
                    w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
                    w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
                    w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
                ],
                (vectors @ self.rt).reshape(-1),
                tau,
                [index, mu, rho],
            ]
        )


def _unit(v: np.ndarray) -> np.ndarray:
    out: np.ndarray = v / np.linalg.norm(v)
    return out


def _close(a: float | np.ndarray, b: float | np.ndarray) -> None:
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


def test_the_row_layout_is_the_recordings() -> None:
    assert len(BASE_COLUMNS) == nc.ROW_BASE


@pytest.mark.parametrize("seed", range(3))
def test_the_compiled_cycle_is_the_python_one(seed: int) -> None:
    rng = np.random.default_rng(seed)
    tp = rng.uniform(-0.5, 0.5, 3)
    q_task = _unit(rng.normal(size=4))
    lo, hi = np.array([-0.3, -0.3, -0.2]), np.array([0.3, 0.3, 0.4])
    limit = 20.0
    x, wrench = np.zeros(3), np.zeros(6)
    q, dq = rng.uniform(-2, 2, 7), np.zeros(7)
    twist, fd, quat = np.zeros(6), np.zeros(6), np.zeros(4)
    row = np.zeros(len(BASE_COLUMNS) + 2)  # two task-state columns after the base
    tally = np.zeros(nc.T_SIZE)
    tally[nc.T_Q_MIN : nc.T_Q_MIN + 7] = q
    tally[nc.T_Q_MAX : nc.T_Q_MAX + 7] = q
    cycle = nc.Cycle(
        tally,
        x,
        wrench,
        q,
        dq,
        twist,
        fd,
        quat,
        row,
        tp,
        q_task,
        quat_to_matrix(q_task),
        lo,
        hi,
        limit,
        CONTACT_N,
        OVER_STEPS,
    )
    ref = PythonCycle(tp, q_task, lo, hi, limit, q.copy())
    rt = quat_to_matrix(q_task)
    verdicts = {nc.GUARD_OK: 0, nc.GUARD_FORCE: 0, nc.GUARD_WORKSPACE: 0}
    for k in range(400):
        # the state arrays are written in place, as a backend writes its own
        in_box = rng.random() < 0.9
        x[:] = tp + rt @ rng.uniform(lo, hi) if in_box else tp + rt @ (hi + 0.1)
        pressing = 100 <= k < 130 or rng.random() < 0.3
        wrench[:] = rng.normal(0, 25.0 if pressing else 0.2, 6)
        q[:] = q + rng.normal(0, 0.01, 7)
        dq[:] = rng.normal(0, 1.0, 7)
        twist[:] = rng.normal(0, 0.2, 6)
        fd[:] = rng.normal(0, 5.0, 6) if rng.random() < 0.5 else 0.0
        quat[:] = _unit(rng.normal(size=4))
        if k in (50, 51, 300):  # a non-finite sample: the maxima keep it as the loop did
            wrench[int(rng.integers(6))] = math.nan
            dq[int(rng.integers(7))] = math.nan
        J = rng.normal(size=(6, 7))
        J_given = np.asfortranarray(J) if k % 2 else J  # some dynamics' own, in F order
        x_d, tau = rng.normal(size=3), rng.normal(size=7)
        applying = rng.random() < 0.6
        t = k / 1000
        _close(cycle.pre(), ref.pre(wrench))
        got, want = cycle.guard(applying), ref.guard(applying, x)
        assert got == want, k
        verdicts[got] += 1
        _close(tally[nc.T_LOCAL : nc.T_LOCAL + 3], ref.local)
        _close(cycle.post(J_given), ref.post(q, dq, wrench, J, twist, fd))
        cycle.row(t, x_d, tau, 2, 1.0, 0.75)
        expected = ref.row(t, quat, twist, wrench, fd, x_d, tau, 2, 1.0, 0.75)
        _close(row[: nc.ROW_BASE], expected)
        assert row[nc.ROW_BASE :].tolist() == [0.0, 0.0]  # the task state's: left alone
    assert all(n > 5 for n in verdicts.values()), verdicts
    _close(tally[nc.T_MAX_FORCE], ref.max_force)
    assert (tally[nc.T_N_CONTACT], tally[nc.T_N_APPLY]) == (ref.n_contact, ref.n_apply)
    assert (tally[nc.T_OVER], tally[nc.T_N_OVER]) == (ref.over, ref.n_over)
    for at, want in [
        (nc.T_SUM_CONTACT, ref.sum_contact),
        (nc.T_SUM_APPLY, ref.sum_apply),
        (nc.T_SQ_APPLY, ref.sq_apply),
        (nc.T_MOMENT_MAX, ref.moment_max),
        (nc.T_SPEED_MAX, ref.speed[0]),
        (nc.T_ANGULAR_MAX, ref.speed[1]),
    ]:
        _close(tally[at], want)
    for at, want_arr in [
        (nc.T_Q_MIN, ref.q_lo),
        (nc.T_Q_MAX, ref.q_hi),
        (nc.T_DQ_MAX, ref.dq_max),
        (nc.T_TAU_EXT_MAX, ref.tau_ext_max),
    ]:
        np.testing.assert_allclose(tally[at : at + 7], want_arr, rtol=1e-12, equal_nan=True)
    assert np.isnan(tally[nc.T_DQ_MAX : nc.T_DQ_MAX + 7]).any()  # a NaN sample was kept


def _idle_cycle(
    x: np.ndarray | None = None, q: np.ndarray | None = None, row: np.ndarray | None = None
) -> nc.Cycle:
    """A cycle on zeroed arrays of the contract's shapes (no row unless given), with ``x``,
    ``q`` or ``row`` in their place."""
    z = np.zeros
    return nc.Cycle(
        z(nc.T_SIZE),
        z(3) if x is None else x,
        z(6),
        z(7) if q is None else q,
        z(7),
        z(6),
        z(6),
        z(4),
        z(0) if row is None else row,
        z(3),
        np.array([1.0, 0.0, 0.0, 0.0]),
        np.eye(3),
        z(3),
        z(3),
        1.0,
        0.5,
        5,
    )


def test_arrays_of_the_wrong_size_are_refused() -> None:
    with pytest.raises(ValueError, match="q needs 7"):
        _idle_cycle(q=np.zeros(6))
    with pytest.raises(ValueError, match="row too short"):
        _idle_cycle(row=np.zeros(nc.ROW_BASE - 1))
    cycle = _idle_cycle()
    with pytest.raises(ValueError, match="without a row"):
        cycle.row(0.0, np.zeros(3), np.zeros(7), 0, 1.0, 1.0)
    with pytest.raises(ValueError, match="J is 6 x 7"):
        cycle.post(np.zeros((7, 6)))


def test_a_bound_array_that_would_be_copied_is_refused() -> None:
    """The bound arrays are read in place for the whole run: a float32 or strided one (which a
    conversion would copy once, leaving the cycle reading a stale copy and its guards blind)
    is refused when the cycle is made."""
    _idle_cycle()
    with pytest.raises(TypeError):
        _idle_cycle(x=np.zeros((3, 3))[:, 0])  # a column of a pose matrix: strided
    with pytest.raises(TypeError):
        _idle_cycle(q=np.zeros(7, dtype=np.float32))
