"""A primitive's DMP motion as look-up tables, so the 1 kHz loop only reads rows.

Built once per compiled primitive (:class:`~tactile_dsl.compiled.MotionPolicy`); activated when
the primitive starts, with the start pose x0 and the task frame's pose, which fix the goal g
(Alg. 1 lines 8, 10 and 11 set x0 and g); sampled every control step into preallocated arrays.

Each DMP is expressed in a frame F: the task frame for goals and task-frame offsets, the tool
frame at the start of the primitive for tool-frame offsets. Position, eq. (6) being linear in
(x0, g): x(t) = x0 + R_F ((R_Fᵀ (g − x0)) ∘ ξ(t)), ξ the unit rollout of each axis. Orientation
(Ude et al. 2014), right-invariant in F's coordinates: q(t) = q_F ∗ p(t) ∗ q̄_F ∗ q0, where p runs
from the identity to the relative goal Δ. For offsets Δ is fixed, so p is tabulated once; for
an absolute goal, Δ is known at activation, and for a DMP without learned weights p is the
geodesic p(t) = exp(ξ(t) r / 2), r = 2 log Δ (exact: identical per-axis forcing keeps the motion
on the geodesic); with learned weights p is integrated from the start of the primitive.

Activation only fixes x0, g and the frames (a few hundred scalar operations), so that starting a
primitive fits inside one control period; the tables are filled as they are read,
:data:`ROWS_PER_STEP` rows at a time (:data:`RK4_ROWS_PER_STEP` for an RK4-integrated learned
orientation, which costs more per row) whenever fewer than :data:`LEAD_ROWS` lie ahead of the
row read. Rows a primitive never reaches, because a transition ends it early, are never
filled; a row asked for out of turn is filled on demand. Each fill is a handful of matrix
products: the world quaternions are p(t) times one 4×4 matrix, their rotation matrices p ⊗ p
times one 16×9 matrix, both fixed at activation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..compiled import FloatArray, MotionPolicy
from ..geometry import (
    QUAT_ROTATION_QUADRATIC,
    quat_exp,
    quat_exp_one,
    quat_left_matrix,
    quat_log,
    quat_product,
    quat_right_matrix,
    quat_rotation_vector,
    quat_times,
    quat_to_matrix,
)
from ..panda_limits import CONTROL_PERIOD_S
from .basis import DmpConstants, forcing_scale
from .fit import minimum_jerk_weights
from .position_dmp import unit_rollout
from .quaternion_dmp import QuaternionDmp, QuaternionIntegration

__all__ = ["LEAD_ROWS", "RK4_ROWS_PER_STEP", "ROWS_PER_STEP", "MotionSample", "PrimitiveMotion"]

_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
SETTLE = 1.0  # tables run on for this many durations after λ, while the DMP settles on g
ROWS_PER_STEP = 32  # rows filled at most per control step ...
RK4_ROWS_PER_STEP = 8  # ... (for an RK4-integrated learned orientation) ...
LEAD_ROWS = 8  # ... when fewer than this many rows ahead of the row read are filled


_ROTATION_QUADRATIC_9 = QUAT_ROTATION_QUADRATIC.reshape(9, 4, 4)  # Q_ij, (i, j) row-major


def _unit(q: FloatArray) -> FloatArray:
    """q (4,) / |q| (float arithmetic: an activation is inside a control cycle)."""
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return np.array((w / n, x / n, y / n, z / n))


@dataclass(slots=True)
class MotionSample:
    """The desired motion at one instant, world frame; written in place by ``sample``."""

    position: FloatArray = field(default_factory=lambda: np.zeros(3))  # x_d [m]
    quaternion: FloatArray = field(default_factory=lambda: np.array([1.0, 0, 0, 0]))  # q_d
    velocity: FloatArray = field(default_factory=lambda: np.zeros(6))  # [m/s, rad/s]
    acceleration: FloatArray = field(default_factory=lambda: np.zeros(6))  # [m/s², rad/s²]


class PrimitiveMotion:
    """Tables of one primitive's motion; ``activate`` at its start, ``sample`` every step."""

    def __init__(self, policy: MotionPolicy, dt: float = CONTROL_PERIOD_S) -> None:
        self.policy = policy
        self.dt = dt
        d = policy.dmp
        self.constants = DmpConstants(d.n_basis, d.alpha_z, d.beta_z, d.alpha_s)
        self.duration = policy.duration
        mj = minimum_jerk_weights(self.constants)
        w_pos = d.weights_position if d.weights_position is not None else np.tile(mj, (3, 1))
        self._pos_fixed = d.scale_position
        self._unit_pos = unit_rollout(
            w_pos, self.duration, self.constants, dt, d.integration, SETTLE
        )
        self.n_steps = len(self._unit_pos.y)
        self._w_rot = d.weights_orientation
        self._unit_rot = (
            unit_rollout(mj, self.duration, self.constants, dt, d.integration, SETTLE)
            if self._w_rot is None
            else None
        )
        # relative orientation rollout p(t) for offsets: fixed, tabulated once
        self._p_fixed: tuple[FloatArray, FloatArray, FloatArray] | None = None
        if policy.mode == "offset":
            r = policy.rotation if policy.rotation is not None else np.zeros(3)
            self._p_fixed = self._relative_rollout(np.asarray(r, float))
        # ... and for goals with learned weights, integrated from each activation on
        self._p_run = (
            QuaternionIntegration(
                QuaternionDmp(self._w_rot, self.duration, self.constants, d.scale_orientation),
                dt,
                d.integration,
                SETTLE,
            )
            if self._w_rot is not None
            else None
        )
        rk4 = self._p_run is not None and d.integration == "rk4"
        self._chunk = RK4_ROWS_PER_STEP if rk4 else ROWS_PER_STEP  # rows per fill
        n = self.n_steps
        self._pos = np.zeros((n, 3))
        self._vel = np.zeros((n, 6))
        self._acc = np.zeros((n, 6))
        self._quat = np.zeros((n, 4))
        self._rot = np.zeros((n, 3, 3))
        self._tool_turn = np.zeros(n)
        self._d3, self._d6 = np.zeros(3), np.zeros(6)  # interpolate's differences
        self.goal_position = np.zeros(3)
        self.goal_quaternion = np.array([1.0, 0, 0, 0])
        self.start_position = np.zeros(3)
        self.start_quaternion = np.array([1.0, 0, 0, 0])
        # what an activation fixes, for the rows filled after it
        self.filled = 0  # rows [0, filled) of the tables are those of the current activation
        self._source: str = "fixed"  # p(t) from: "fixed" (offsets), "geodesic", "integrated"
        self._r = np.zeros(3)  # the geodesic's rotation vector [rad]
        self._move = np.zeros(3)  # g − x0, world [m]
        self._shape = np.zeros((3, 3))  # diag(forcing scale) R_Fᵀ: B(t) rows -> world [m]
        self._frame_t = np.eye(3)  # R_Fᵀ, for row vectors in F's axes
        self._to_world = np.eye(4)  # (L(q_F) R(q̄_F ∗ q0))ᵀ: p(t) rows -> q(t) rows
        self._to_matrix = np.zeros((16, 9))  # (p ⊗ p) rows -> R(q(t)) rows
        self._turn_axis = np.array([0.0, 0.0, 1.0])  # R_Fᵀ (q0's z axis): log p -> tool turn

    # ------------------------------------------------------------------ set-up (not per step)

    def _relative_rollout(self, r: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """p(t) from the identity to Δ = exp(r/2), r the rotation vector [rad] (any angle: the
        geodesic keeps its winding), its angular velocity and acceleration (F's axes)."""
        delta = quat_exp(0.5 * r)
        if self._unit_rot is not None:
            xi = self._unit_rot.y  # (T, 1)
            p = quat_exp(0.5 * xi * r[None, :])
            return p, self._unit_rot.yd * r[None, :], self._unit_rot.ydd * r[None, :]
        assert self._w_rot is not None
        dmp = QuaternionDmp(
            self._w_rot, self.duration, self.constants, self.policy.dmp.scale_orientation
        )
        roll = dmp.rollout(
            np.array([1.0, 0, 0, 0]), delta, self.dt, self.policy.dmp.integration, SETTLE
        )
        return roll.x, roll.xd, roll.xdd

    def activate(
        self,
        x0_position: FloatArray,
        x0_quaternion: FloatArray,
        task_position: FloatArray,
        task_quaternion: FloatArray,
        goal_position: FloatArray | None = None,
        goal_quaternion: FloatArray | None = None,
    ) -> None:
        """Fix x0 and g (world frame) and fill the first rows of the tables. ``goal_position``
        and ``goal_quaternion`` override g, as the blending does after a contact loss (Alg. 1
        line 10: g ← the last pose in contact)."""
        pol = self.policy
        x0 = np.asarray(x0_position, float)
        q0 = _unit(x0_quaternion)
        ow, ox, oy, oz = q0.tolist()
        qt = _unit(task_quaternion)
        rt = quat_to_matrix(qt)
        if pol.mode == "goal" or goal_quaternion is not None:
            # an absolute goal, or a goal set by the blending: orientation in the task frame
            frame_rot, frame_q = rt, qt
            if goal_quaternion is not None:
                qg = np.asarray(goal_quaternion, float)
            else:
                qg = q0 if pol.orientation is None else quat_product(qt, pol.orientation)
            if pol.mode == "goal" and pol.position is not None:
                g = np.asarray(task_position, float) + rt @ pol.position
            else:
                g = x0.copy()
            # Δ = q̄ₜ ∗ q_g ∗ q̄0 ∗ qₜ, in float arithmetic (an activation is inside its cycle)
            tw, tx, ty, tz = qt.tolist()
            gw, gx, gy, gz = (float(v) for v in qg)
            left = quat_times((tw, -tx, -ty, -tz), (gw, gx, gy, gz))
            delta = np.array(quat_times(left, quat_times((ow, -ox, -oy, -oz), (tw, tx, ty, tz))))
            if self._p_run is not None:
                self._source = "integrated"
                self._p_run.reset(_IDENTITY, delta)
            else:
                self._source = "geodesic"
                self._r[:] = quat_rotation_vector(delta)
        else:
            frame_rot, frame_q = (rt, qt) if pol.frame == "task" else (quat_to_matrix(q0), q0)
            off = pol.position if pol.position is not None else np.zeros(3)
            g = x0 + frame_rot @ off
            self._source = "fixed"
        if goal_position is not None:
            g = np.asarray(goal_position, float).copy()
        span = frame_rot.T @ (g - x0)  # in F's axes
        self._move[:] = g - x0
        self._shape[:] = forcing_scale(span, self._pos_fixed)[:, None] * frame_rot.T
        self._frame_t[:] = frame_rot.T
        # q(t) = q_F ∗ p(t) ∗ q̄_F ∗ q0, linear in p; R(q(t)) quadratic in p
        fw, fx, fy, fz = frame_q.tolist()
        m = quat_left_matrix(frame_q) @ quat_right_matrix(
            quat_times((fw, -fx, -fy, -fz), (ow, ox, oy, oz))
        )
        self._to_world[:] = m.T
        # row (a, b), column (i, j): (mᵀ Q_ij m)_ab, nine 4 × 4 products at once
        q_mat = np.matmul(m.T, np.matmul(_ROTATION_QUADRATIC_9, m))
        self._to_matrix[:] = q_mat.reshape(9, 16).T
        # the turn about the tool's start axis: q(t) ∗ q̄0 = q_F ∗ p ∗ q̄_F, a rotation by R_F log p
        self._turn_axis[:] = frame_rot.T @ quat_to_matrix(q0)[:, 2]
        self.start_position[:] = x0
        self.start_quaternion[:] = q0
        self.goal_position[:] = g
        # the goal orientation: the last row's (rows are filled from the first step on)
        if self._source == "fixed":
            assert self._p_fixed is not None
            p_end = self._p_fixed[0][-1]
        elif self._source == "geodesic":
            assert self._unit_rot is not None
            rx, ry, rz = (0.5 * float(self._unit_rot.y[-1, 0]) * self._r).tolist()
            p_end = np.array(quat_exp_one((rx, ry, rz)))
        else:  # the goal the integrated DMP converges on
            p_end = delta
        self.goal_quaternion[:] = m @ p_end
        self.filled = 0

    def fill(self, rows: int) -> None:
        """Fill the tables' rows up to ``rows`` now, in one go (no more than asked: a
        primitive's first command fills what it reads, the rest follow once it is sent)."""
        self._fill_to(rows)

    def _fill_to(self, rows: int) -> None:
        """Fill the tables' rows up to ``rows`` (in order)."""
        b = min(rows, self.n_steps)
        if b > self.filled:
            self._fill_rows(self.filled, b)
            self.filled = b

    def _fill_rows(self, a: int, b: int) -> None:
        """Rows [a, b) of the tables from what the activation fixed."""
        if self._source == "fixed":
            assert self._p_fixed is not None
            p, wp, ap = (arr[a:b] for arr in self._p_fixed)
        elif self._source == "geodesic":
            assert self._unit_rot is not None
            u = self._unit_rot
            p = quat_exp(0.5 * u.y[a:b] * self._r)
            wp, ap = u.yd[a:b] * self._r, u.ydd[a:b] * self._r
        else:
            assert self._p_run is not None
            self._p_run.until(b)
            p, wp, ap = self._p_run.x[a:b], self._p_run.xd[a:b], self._p_run.xdd[a:b]
        # x(t) = x0 + (g − x0) A(t) + R_F (scale ∘ B(t)) (eq. 6 is linear in x0 and g)
        u = self._unit_pos
        for table, shape_rows, step_rows in (
            (self._pos, u.b[a:b], u.a[a:b]),
            (self._vel[:, :3], u.bd[a:b], u.ad[a:b]),
            (self._acc[:, :3], u.bdd[a:b], u.add[a:b]),
        ):
            rows = table[a:b]
            np.matmul(shape_rows, self._shape, out=rows)
            rows += step_rows * self._move
        self._pos[a:b] += self.start_position
        np.matmul(p, self._to_world, out=self._quat[a:b])
        pp = (p[:, :, None] * p[:, None, :]).reshape(b - a, 16)
        np.matmul(pp, self._to_matrix, out=self._rot[a:b].reshape(b - a, 9))
        np.matmul(quat_log(p), 2.0 * self._turn_axis, out=self._tool_turn[a:b])
        np.matmul(wp, self._frame_t, out=self._vel[a:b, 3:])
        np.matmul(ap, self._frame_t, out=self._acc[a:b, 3:])

    def complete(self) -> None:
        """Fill the rest of the tables now (off-line use: plots, tests)."""
        self._fill_to(self.n_steps)

    # ------------------------------------------------------------------ the 1 kHz part

    def index(self, t: float) -> int:
        """The table row for time ``t`` [s] since activation (the last row after the end)."""
        k = int(t / self.dt + 0.5)
        return self.n_steps - 1 if k >= self.n_steps else 0 if k < 0 else k

    def advance(self, k: int) -> None:
        """Once per control step, before row ``k`` is read: when fewer than
        :data:`LEAD_ROWS` rows beyond ``k`` are filled, fill the next :data:`ROWS_PER_STEP`
        (at least up to ``k``)."""
        if self.filled <= k + LEAD_ROWS and self.filled < self.n_steps:
            self._fill_to(max(self.filled + self._chunk, k + 1))

    def sample(self, t: float, out: MotionSample) -> None:
        """Write the desired motion at time ``t`` since activation into ``out``."""
        k = self.index(t)
        if k >= self.filled:
            self._fill_to(k + 1)
        out.position[:] = self._pos[k]
        out.quaternion[:] = self._quat[k]
        out.velocity[:] = self._vel[k]
        out.acceleration[:] = self._acc[k]

    def bind(self, k: int, inp: Any) -> None:
        """Point ``inp``'s x_d, R_d, ẋ_d, ẍ_d at row ``k`` of the tables (read-only views, no
        copies: the controller only reads them; a filled row changes only at activation)."""
        if k >= self.filled:
            self._fill_to(k + 1)
        inp.x_d = self._pos[k]
        inp.R_d = self._rot[k]
        inp.v_d = self._vel[k]
        inp.a_d = self._acc[k]

    def interpolate(self, s: float, pos: FloatArray, vel: FloatArray, acc: FloatArray) -> None:
        """x_d (3,), ẋ_d (6,), ẍ_d (6,) at DMP time ``s`` [s] between rows, linearly, into the
        caller's buffers (a motion run slower than its tables, whose rows would otherwise
        step); the last row's beyond the end."""
        u = s / self.dt
        k = int(u) if u > 0.0 else 0
        last = self.n_steps - 1
        if k >= last:
            self._fill_to(self.n_steps)
            pos[:] = self._pos[last]
            vel[:] = self._vel[last]
            acc[:] = self._acc[last]
            return
        if k + 2 > self.filled:
            self._fill_to(k + 2)
        w = u - k
        d3, d6 = self._d3, self._d6
        np.subtract(self._pos[k + 1], self._pos[k], out=d3)
        d3 *= w
        np.add(self._pos[k], d3, out=pos)
        np.subtract(self._vel[k + 1], self._vel[k], out=d6)
        d6 *= w
        np.add(self._vel[k], d6, out=vel)
        np.subtract(self._acc[k + 1], self._acc[k], out=d6)
        d6 *= w
        np.add(self._acc[k], d6, out=acc)

    def tool_turn_at(self, k: int) -> float:
        """Rotation about the start tool axis commanded by row ``k`` [rad] (joint 7's share)."""
        if k >= self.filled:
            self._fill_to(k + 1)
        return float(self._tool_turn[k])

    def quaternion_at(self, k: int) -> FloatArray:
        """q_d (4,) of row ``k``, world frame (a view of the table)."""
        if k >= self.filled:
            self._fill_to(k + 1)
        row: FloatArray = self._quat[k]
        return row
