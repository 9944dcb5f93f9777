"""The arm's dynamics evaluated in the compiled control step: the same terms as
:class:`~tactile_dsl.robot.dynamics.PinocchioDynamics` (M, C q̇ (+ g), the tip's pose and its
Jacobian in world axes), by pinocchio's algorithms compiled into
:mod:`~tactile_dsl.control.native_law` (``native_chain.cpp``), on a copy of the controller's
pinocchio model taken joint by joint: each joint's placement in its parent, its axis, the body
inertia it carries (the tool's merged into the last), the tip frame and gravity.

With these dynamics the controller's step is one call: the model terms and the law are
evaluated together, with no pass back through Python in between. The arrays (``M``, ``bias``,
``J``, ``x``, ``R``) are views of the compiled model's buffers, overwritten by every update.
Only a serial chain of revolute joints about a joint axis is taken (the Panda of
example-robot-data's URDF is one); :func:`chain_supported` says whether a model is.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..compiled import FloatArray
from ..errors import TskillError
from ..robot.dynamics import Dynamics
from ..robot.panda import PinocchioPanda
from . import native_law as law

__all__ = ["ChainDynamics", "chain_supported"]

_AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
N_JOINTS = 7


def chain_supported(model: Any) -> bool:
    """Whether ``model`` (a pin.Model) is a chain the compiled dynamics take: seven revolute
    joints about their own x, y or z axis, each one's parent the one before."""
    if model.nq != N_JOINTS or model.nv != N_JOINTS or model.njoints != N_JOINTS + 1:
        return False
    return all(
        model.joints[j].shortname() in _AXES and model.parents[j] == j - 1
        for j in range(1, N_JOINTS + 1)
    )


def _placement_row(placement: Any) -> list[float]:
    """An SE3 as 12 numbers: the rotation row by row, then the translation [m]."""
    rotation = np.asarray(placement.rotation, float).reshape(-1).tolist()
    translation = np.asarray(placement.translation, float).tolist()
    return [*rotation, *translation]


class ChainDynamics(Dynamics):
    name = "pinocchio"

    def __init__(self, robot: PinocchioPanda, includes_gravity: bool = True) -> None:
        super().__init__(includes_gravity)
        model = robot.model
        if not chain_supported(model):
            raise TskillError("the compiled dynamics take a chain of 7 revolute joints only")
        joints = range(1, N_JOINTS + 1)
        inertias = []
        for j in joints:
            inertia = model.inertias[j]
            i = np.asarray(inertia.inertia, float)
            inertias += [
                float(inertia.mass),
                *np.asarray(inertia.lever, float).tolist(),
                i[0, 0],
                i[0, 1],
                i[1, 1],
                i[0, 2],
                i[1, 2],
                i[2, 2],
            ]
        frame = model.frames[robot.tip_frame]
        gravity = np.asarray(model.gravity.linear, float) if includes_gravity else np.zeros(3)
        self.robot = robot
        self.chain = law.Chain(
            np.array([float(model.parents[j]) for j in joints]),
            np.array([float(_AXES[model.joints[j].shortname()]) for j in joints]),
            np.array([v for j in joints for v in _placement_row(model.jointPlacements[j])]),
            np.array(inertias),
            np.array([float(frame.parentJoint), *_placement_row(frame.placement)]),
            gravity,
        )
        c = self.chain
        self.M, self.bias, self.J, self.x, self.R = c.M, c.bias, c.J, c.x, c.R

    def update(self, q: FloatArray, dq: FloatArray) -> None:
        self.chain.update(q, dq)
