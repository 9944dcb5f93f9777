"""The force profile of a primitive: eq. (8) f = Ω (x_zf − x), switched by contact (eq. 9).

f_d is the wrench the tool exerts on the workpiece, world frame, [N] and [Nm]. A primitive's
profile is either none (pure impedance), a constant wrench in the task or tool frame, or the
virtual stiffness model of eq. (8) in the task frame: f_d = Ω (x_zf − x) with Ω diagonal. Eq.
(9) switches it: f_d applies only in contact, and is zero otherwise; whether the tool is in
contact is decided by the caller (the blending, from the measured wrench, eq. 20). A profile made
with ``switched_by_contact=False`` ignores that: the seed's Fig. 5 baseline carries f_d in the
impedance set point, as part of the motion, which no contact switches.

Where eq. (8) is evaluated. Eq. (8) is the seed's state-dependent, time-invariant law: the force
responds to the deviation of the actual motion x_r from x_zf. The caller passes the position to
evaluate it at: the measured tip position x_r while a skill runs (the blending does), so that
the press grows where the workpiece resists (the tool stays short of where it would go) and
eases where it yields, and a model fitted to demonstrated (x_r, f) pairs
(:func:`fit_virtual_stiffness`) is replayed as it was fitted. Eq. (9)'s f_d = Ω (x_zf − x_d),
along the desired motion, is the same law evaluated on the plan: a function of time only, which
cannot adapt to the workpiece; a caller without a measurement (an open-loop replay) passes x_d.

Saturation. A profile may bound eq. (8)'s magnitude: |f_d| ≤ ``max_force`` [N], Ω (x_zf − x)
scaled down to that magnitude (its direction kept) where it is larger. A steep Ω with a bound
is a press of at most ``max_force`` that eases to nothing over the last |f_d| / Ω before x_zf:
the tool pushes with the bound until it has gone in to where the law's force falls to what the
workpiece holds, and stays there, with f_d itself (not ρ_frc of eq. 16) easing, so that the
force controller tracks it throughout.

Fitting Ω and x_zf. The seed suggests learning Ω by reinforcement learning. We fit it instead by
regularised linear least squares on the recorded contact samples, axis by axis: eq. (8) is linear
in (Ω, Ω x_zf), so the fit is closed-form, needs only the demonstration itself (no trials on the
robot), and is deterministic; the small ridge term keeps Ω near zero where the force does not
depend on the position, which is how a constant pressing force shows itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..compiled import FloatArray, ForceProfile
from ..geometry import quat_to_matrix

__all__ = ["ForceFit", "PrimitiveForce", "fit_virtual_stiffness"]


class PrimitiveForce:
    """Evaluates f_d every step into a preallocated (6,) array; ``switched_by_contact``: eq. (9)
    applies (False: f_d whatever the caller says of the contact)."""

    def __init__(self, profile: ForceProfile, *, switched_by_contact: bool = True) -> None:
        self.profile = profile
        self.switched_by_contact = switched_by_contact
        self._wrench_world = np.zeros(6)
        self._task_rot = np.eye(3)
        self._task_pos = np.zeros(3)
        self._omega = np.asarray(profile.stiffness, float)
        self._xzf = np.asarray(profile.zero_force_position, float)
        self._max_force = float(profile.max_force)
        self._tmp = np.zeros(3)
        self._local = np.zeros(3)

    def activate(
        self,
        task_position: FloatArray,
        task_quaternion: FloatArray,
        first_contact: FloatArray | None = None,
    ) -> None:
        """Fix the task frame's pose (world) for this activation, and x_zf's origin: the task
        frame's, or ``first_contact`` (3,) [m], world, where the skill first made contact, for
        a profile whose x_zf is measured from there."""
        self._task_rot[:] = quat_to_matrix(np.asarray(task_quaternion, float))
        from_contact = self.profile.zero_force_from == "first_contact"
        self._task_pos[:] = (
            first_contact if from_contact and first_contact is not None else task_position
        )
        w = self.profile.wrench
        if self.profile.mode == "wrench" and self.profile.frame == "task":
            self._wrench_world[:3] = self._task_rot @ w[:3]
            self._wrench_world[3:] = self._task_rot @ w[3:]

    def evaluate(
        self, x: FloatArray, tool_rot: FloatArray, in_contact: bool, out: FloatArray
    ) -> None:
        """f_d with eq. (8) at the tip position ``x`` (3,) [m], world (the measured x_r, or x_d
        without a measurement), into ``out`` (6,) [N, Nm]; zero without contact (eq. 9, where
        switched by it)."""
        mode = self.profile.mode
        if mode == "none" or (self.switched_by_contact and not in_contact):
            out[:] = 0.0
            return
        if mode == "wrench":
            if self.profile.frame == "task":
                out[:] = self._wrench_world
            else:
                w = self.profile.wrench
                np.dot(tool_rot, w[:3], out=out[:3])
                np.dot(tool_rot, w[3:], out=out[3:])
            return
        # eq. (8) in task coordinates: Ω ∘ (x_zf − R_tᵀ (x − p_t)), then back to the world
        # (p_t: the task frame's origin, or the skill's first contact for a law measured there)
        np.subtract(x, self._task_pos, out=self._tmp)
        np.dot(self._tmp, self._task_rot, out=self._local)  # R_tᵀ (x − p_t)
        np.subtract(self._xzf, self._local, out=self._tmp)
        self._tmp *= self._omega
        if self._max_force < math.inf:
            fx, fy, fz = self._tmp.tolist()
            magnitude = math.sqrt(fx * fx + fy * fy + fz * fz)
            if magnitude > self._max_force:  # saturated: the direction kept, |f_d| = max_force
                self._tmp *= self._max_force / magnitude
        np.dot(self._task_rot, self._tmp, out=out[:3])
        out[3:] = 0.0


@dataclass(frozen=True, slots=True)
class ForceFit:
    """Result of fitting eq. (8) per axis: Ω [N/m], x_zf [m], the constant force where Ω ≈ 0,
    and the RMS residual [N]."""

    stiffness: FloatArray  # (3,)
    zero_force_position: FloatArray  # (3,)
    mean_force: FloatArray  # (3,)
    rmse: FloatArray  # (3,)


def fit_virtual_stiffness(
    x: FloatArray,
    f: FloatArray,
    ridge_span: float = 1e-4,
    min_stiffness: float = 1.0,
    significance: float = 3.0,
) -> ForceFit:
    """Fit f = Ω (x_zf − x) per axis to contact samples x (T, 3) [m] and f (T, 3) [N].

    Linear least squares on f = a − Ω x with a = Ω x_zf, ridge-regularised towards Ω = 0 as if
    the positions had spread ``ridge_span`` [m] more: where the position barely moves, the force
    says nothing about a stiffness. Ω is kept non-negative and only where it is significant
    (more than ``significance`` standard errors and ``min_stiffness`` [N/m]); elsewhere the axis
    is a constant force, reported in ``mean_force``, with x_zf at the axis' mean position.
    """
    x = np.asarray(x, float)
    f = np.asarray(f, float)
    if x.shape != f.shape or x.ndim != 2 or x.shape[1] != 3 or len(x) < 3:
        raise ValueError("need at least 3 samples of x (T, 3) and f (T, 3)")
    n = len(x)
    omega, xzf, mean, rmse = np.zeros(3), np.zeros(3), f.mean(axis=0), np.zeros(3)
    for k in range(3):
        xc = x[:, k] - x[:, k].mean()
        fc = f[:, k] - f[:, k].mean()
        sxx = float(xc @ xc)
        slope = float(xc @ fc) / (sxx + n * ridge_span**2)  # d f / d x = −Ω
        resid = fc - slope * xc
        stderr = math.sqrt(float(resid @ resid) / max(n - 2, 1) / max(sxx, 1e-300))
        om = -slope
        if om < min_stiffness or om < significance * stderr:
            xzf[k] = x[:, k].mean()
            rmse[k] = float(np.sqrt(np.mean(fc**2)))
            om = 0.0
        else:
            xzf[k] = x[:, k].mean() + f[:, k].mean() / om
            rmse[k] = float(np.sqrt(np.mean((f[:, k] - om * (xzf[k] - x[:, k])) ** 2)))
        omega[k] = om
    return ForceFit(omega, xzf, mean, rmse)
