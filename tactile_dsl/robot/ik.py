"""Inverse kinematics for start poses: damped least squares on pinocchio's model (not in the
1 kHz loop)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..compiled import FloatArray
from ..errors import TskillError
from ..panda_limits import Q_MAX_RAD, Q_MIN_RAD
from .panda import PinocchioPanda

__all__ = ["solve_ik"]


def solve_ik(
    robot: PinocchioPanda,
    position: FloatArray,
    rotation: FloatArray,
    q_init: FloatArray,
    *,
    posture: FloatArray | None = None,
    iterations: int = 500,
    tolerance: float = 1e-6,
) -> FloatArray:
    """Joint angles [rad] that put the tool tip at ``position`` [m] with ``rotation`` (world),
    staying near ``posture`` in the null space; raises :class:`TskillError` if unreachable."""
    model, data, fid = robot.model, robot.data, robot.tip_frame
    target = pin.SE3(np.asarray(rotation, float), np.asarray(position, float))
    q = np.array(q_init, dtype=float)
    rest = q.copy() if posture is None else np.asarray(posture, float)
    lo, hi = np.array(Q_MIN_RAD) + 0.02, np.array(Q_MAX_RAD) - 0.02
    err = np.ones(6)
    for _ in range(iterations):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        current = data.oMf[fid]
        err = np.concatenate(
            (
                target.translation - current.translation,
                pin.log3(target.rotation @ current.rotation.T),
            )
        )
        if np.linalg.norm(err) < tolerance:
            return q
        pin.computeJointJacobians(model, data, q)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        JJt = J @ J.T + 1e-6 * np.eye(6)
        dq = J.T @ np.linalg.solve(JJt, err)
        null = np.eye(7) - J.T @ np.linalg.solve(JJt, J)
        dq += null @ ((0.1 if np.linalg.norm(err) > 1e-4 else 0.0) * (rest - q))
        q = np.clip(q + dq, lo, hi)
    raise TskillError(
        f"the start pose is out of the Panda's reach (residual {np.linalg.norm(err):.3g})"
    )
