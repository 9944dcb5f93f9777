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
on the geodesic); with learned weights p is integrated at activation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..compiled import FloatArray, MotionPolicy
from ..geometry import quat_to_matrix
from .dmp import (
    DmpConstants,
    QuaternionDmp,
    forcing_scale,
    minimum_jerk_weights,
    quat_conj,
    quat_exp,
    quat_log,
    quat_mul,
    unit_rollout,
)

__all__ = ["MotionSample", "PrimitiveMotion", "quat_to_matrix"]

CONTROL_DT = 1e-3  # [s]
SETTLE = 1.0  # tables run on for this many durations after λ, while the DMP settles on g


def _quats_to_matrices(q: FloatArray) -> FloatArray:
    """(T, 4) unit quaternions -> (T, 3, 3) rotation matrices."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    out = np.empty((len(q), 3, 3))
    out[:, 0, 0] = 1 - 2 * (y * y + z * z)
    out[:, 0, 1] = 2 * (x * y - z * w)
    out[:, 0, 2] = 2 * (x * z + y * w)
    out[:, 1, 0] = 2 * (x * y + z * w)
    out[:, 1, 1] = 1 - 2 * (x * x + z * z)
    out[:, 1, 2] = 2 * (y * z - x * w)
    out[:, 2, 0] = 2 * (x * z - y * w)
    out[:, 2, 1] = 2 * (y * z + x * w)
    out[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return out


@dataclass(slots=True)
class MotionSample:
    """The desired motion at one instant, world frame; written in place by ``sample``."""

    position: FloatArray = field(default_factory=lambda: np.zeros(3))  # x_d [m]
    quaternion: FloatArray = field(default_factory=lambda: np.array([1.0, 0, 0, 0]))  # q_d
    velocity: FloatArray = field(default_factory=lambda: np.zeros(6))  # [m/s, rad/s]
    acceleration: FloatArray = field(default_factory=lambda: np.zeros(6))  # [m/s², rad/s²]


class PrimitiveMotion:
    """Tables of one primitive's motion; ``activate`` at its start, ``sample`` every step."""

    def __init__(self, policy: MotionPolicy, dt: float = CONTROL_DT) -> None:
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
        n = self.n_steps
        self._pos = np.zeros((n, 3))
        self._vel = np.zeros((n, 6))
        self._acc = np.zeros((n, 6))
        self._quat = np.zeros((n, 4))
        self._rot = np.zeros((n, 3, 3))
        self._tool_turn = np.zeros(n)
        self.goal_position = np.zeros(3)
        self.goal_quaternion = np.array([1.0, 0, 0, 0])
        self.start_position = np.zeros(3)
        self.start_quaternion = np.array([1.0, 0, 0, 0])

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
        """Fix x0 and g (world frame) and fill the tables. ``goal_position`` and
        ``goal_quaternion`` override g, as the blending does after a contact loss (Alg. 1
        line 10: g ← the last pose in contact)."""
        pol = self.policy
        x0 = np.asarray(x0_position, float)
        q0 = np.asarray(x0_quaternion, float) / np.linalg.norm(x0_quaternion)
        qt = np.asarray(task_quaternion, float) / np.linalg.norm(task_quaternion)
        rt = quat_to_matrix(qt)
        if pol.mode == "goal" or goal_quaternion is not None:
            # an absolute goal, or a goal set by the blending: orientation in the task frame
            frame_rot, frame_q = rt, qt
            if goal_quaternion is not None:
                qg = np.asarray(goal_quaternion, float)
            else:
                qg = q0 if pol.orientation is None else quat_mul(qt, pol.orientation)
            if pol.mode == "goal" and pol.position is not None:
                g = np.asarray(task_position, float) + rt @ pol.position
            else:
                g = x0.copy()
            delta = quat_mul(quat_mul(quat_conj(qt), qg), quat_mul(quat_conj(q0), qt))
            p, wp, ap = self._relative_rollout(2.0 * quat_log(delta))
        else:
            frame_rot, frame_q = (rt, qt) if pol.frame == "task" else (quat_to_matrix(q0), q0)
            off = pol.position if pol.position is not None else np.zeros(3)
            g = x0 + frame_rot @ off
            assert self._p_fixed is not None
            p, wp, ap = self._p_fixed
        if goal_position is not None:
            g = np.asarray(goal_position, float).copy()
        span_f = frame_rot.T @ (g - x0)  # (3,) in F's axes
        y, yd, ydd = self._unit_pos.scaled(span_f, forcing_scale(span_f, self._pos_fixed))
        self._pos[:] = x0 + y @ frame_rot.T
        self._vel[:, :3] = yd @ frame_rot.T
        self._acc[:, :3] = ydd @ frame_rot.T
        # q(t) = q_F ∗ p(t) ∗ q̄_F ∗ q0; ω and α rotate from F's axes to the world's
        left = np.broadcast_to(frame_q, p.shape)
        right = quat_mul(quat_conj(frame_q), q0)
        self._quat[:] = quat_mul(quat_mul(left, p), np.broadcast_to(right, p.shape))
        self._rot[:] = _quats_to_matrices(self._quat)
        # the commanded turn about the tool's own axis, for the null-space posture of joint 7
        turn = 2.0 * quat_log(quat_mul(self._quat, np.broadcast_to(quat_conj(q0), p.shape)))
        self._tool_turn[:] = turn @ quat_to_matrix(q0)[:, 2]
        self._vel[:, 3:] = wp @ frame_rot.T
        self._acc[:, 3:] = ap @ frame_rot.T
        self.start_position[:] = x0
        self.start_quaternion[:] = q0
        self.goal_position[:] = g
        self.goal_quaternion[:] = self._quat[-1]

    # ------------------------------------------------------------------ the 1 kHz part

    def index(self, t: float) -> int:
        """The table row for time ``t`` [s] since activation (the last row after the end)."""
        k = int(t / self.dt + 0.5)
        return self.n_steps - 1 if k >= self.n_steps else 0 if k < 0 else k

    def sample(self, t: float, out: MotionSample) -> None:
        """Write the desired motion at time ``t`` since activation into ``out``."""
        k = self.index(t)
        out.position[:] = self._pos[k]
        out.quaternion[:] = self._quat[k]
        out.velocity[:] = self._vel[k]
        out.acceleration[:] = self._acc[k]

    def bind(self, k: int, inp: Any) -> None:
        """Point ``inp``'s x_d, R_d, ẋ_d, ẍ_d at row ``k`` of the tables (read-only views, no
        copies: the controller only reads them; the tables change only at activation)."""
        inp.x_d = self._pos[k]
        inp.R_d = self._rot[k]
        inp.v_d = self._vel[k]
        inp.a_d = self._acc[k]

    def tool_turn_at(self, k: int) -> float:
        """Rotation about the start tool axis commanded by row ``k`` [rad] (joint 7's share)."""
        return float(self._tool_turn[k])

    def quaternion_at(self, k: int) -> FloatArray:
        row: FloatArray = self._quat[k]
        return row
