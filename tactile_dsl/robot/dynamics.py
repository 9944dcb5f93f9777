"""The arm's dynamics as the force/impedance law reads them (eqs. 1 and 10–11 of the seed): the
joint-space inertia M(q), the bias torque C(q, q̇) q̇ (+ g(q) where the command must carry
gravity), and the tool tip's pose and Jacobian J(q).

A :class:`Dynamics` keeps them in arrays allocated once and overwritten by every ``update``
(the controller holds references to them, so a step copies nothing), except J, which an update
may replace (pinocchio's frame Jacobian, returned as a new array, costs less than transporting
its joint Jacobians to the tip into an array held in place); the controller reads ``J`` after
each update. Two sources:

- :class:`PinocchioDynamics`, the default: the URDF model with the skill's tool (forward
  kinematics, joint Jacobians, CRBA for M, RNEA for the bias). Without gravity it runs the same
  passes on its own copy of the model whose gravity is zero, so C q̇ costs no extra pass.
- libfranka's ``Model`` on a robot: the robot's own identified model, evaluated at the state it
  last sent (:class:`~tactile_dsl.backends.franka_backend.FrankaModelDynamics`).

J is the tip Jacobian in world axes, twists [v; ω] of the tip point (pinocchio's
LOCAL_WORLD_ALIGNED; libfranka's zero Jacobian of the end-effector frame, which the Franka
backend sets to the tool tip).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import pinocchio as pin

from ..compiled import FloatArray
from .panda import PinocchioPanda

__all__ = ["Dynamics", "PinocchioDynamics"]


class Dynamics(ABC):
    """M, the bias torque, and the tip's pose and Jacobian at the last ``update``."""

    name: str = "dynamics"

    def __init__(self, includes_gravity: bool) -> None:
        self.includes_gravity = includes_gravity  # bias = C q̇ + g, or C q̇ alone
        self.M: FloatArray = np.zeros((7, 7))  # joint-space inertia [kg m²]
        self.bias: FloatArray = np.zeros(7)  # [Nm]
        self.J: FloatArray = np.zeros((6, 7))  # tip Jacobian, world axes [m/rad, 1] (see above)
        self.x: FloatArray = np.zeros(3)  # tip position, world [m]
        self.R: FloatArray = np.eye(3)  # tip orientation, world

    @abstractmethod
    def update(self, q: FloatArray, dq: FloatArray) -> None:
        """Evaluate at joint angles ``q`` [rad] and velocities ``dq`` [rad/s], in place."""


class PinocchioDynamics(Dynamics):
    name = "pinocchio"

    def __init__(self, robot: PinocchioPanda, includes_gravity: bool = True) -> None:
        super().__init__(includes_gravity)
        self.robot = robot
        model = robot.model
        if not includes_gravity:
            model = pin.Model(model)  # our own copy: the caller's keeps its gravity
            model.gravity = pin.Motion.Zero()
        self.model = model
        self.data = model.createData()
        self.tip = robot.tip_frame
        d = self.data
        # views of pinocchio's data, valid for its life (every pass writes them in place)
        self.M = d.M
        self.bias = d.nle  # C q̇ + g (g = 0 in the gravity-free copy)
        placement = d.oMf[self.tip]
        self.x = placement.translation
        self.R = placement.rotation

    def update(self, q: FloatArray, dq: FloatArray) -> None:
        m, d = self.model, self.data
        # the passes the law needs (computeAllTerms would add the CoM and energies)
        pin.computeJointJacobians(m, d, q)  # forward kinematics and joint Jacobians
        pin.crba(m, d, q)  # M (pinocchio 4 fills it whole)
        pin.nonLinearEffects(m, d, q, dq)  # C q̇ + g
        pin.updateFramePlacement(m, d, self.tip)
        self.J = pin.getFrameJacobian(m, d, self.tip, pin.LOCAL_WORLD_ALIGNED)  # (6, 7), new
