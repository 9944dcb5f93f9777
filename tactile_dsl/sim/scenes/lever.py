"""The ``lever`` scene: a heat-cost-allocator-like housing whose lid is hinged at its back edge
and held by a snap fit, a detent torque that holds it shut up to ``snap_angle_deg`` and then
gives. The lid overhangs the housing's front face, leaving a gap where the lever's nose enters.

Metric (:data:`tactile_dsl.scene_catalog.SCENES`): ``lid_angle`` [rad].
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ...compiled import ToolModel
from ...geometry import quat_exp, quat_mul, quat_to_matrix
from ...robot.panda import mujoco_panda_spec
from ..table import READY_POSE, stiff_friction
from .base import (
    Q_TOOL_DOWN,
    Scene,
    TaskPose,
    add_workpiece,
    default_task_pose,
    finish_scene,
    world_geom,
)

__all__ = ["LeverScene", "build"]


class LeverScene(Scene):
    """The snap fit's detent (``snap_torque`` [Nm] up to ``snap_angle`` [rad] of opening) and
    the lid hinge's indices in the model."""

    snap_torque: float = 0.0
    snap_angle: float = 0.0
    lid_qpos: int = 0
    lid_dof: int = 0

    def extra_physics(self, t: float) -> None:
        # the snap fit's detent: holds the lid shut with up to snap_torque, fading to nothing
        # over the first snap_angle of opening (opening is a negative hinge angle)
        angle = -self.data.qpos[self.lid_qpos]
        hold = self.snap_torque * max(0.0, 1.0 - angle / self.snap_angle) if angle > 0 else 0.0
        self.data.qfrc_applied[self.lid_dof] = hold


def build(tool: ToolModel, s: dict[str, float], pose: TaskPose | None) -> LeverScene:
    """The lever scene for ``tool`` with the resolved settings ``s``, its task frame at ``pose``
    or, if None, where the settings put it."""
    spec = mujoco_panda_spec(
        tool,
        tip_shape="sphere",
        tip_radius=0.003,
        tip_friction=(0.3 * s["friction_scale"], 0.001, 1e-5),
    )
    # the housing's front faces the robot
    task_p, task_q = pose or default_task_pose(s, yaw=math.pi, reach=0.12)
    wp = add_workpiece(spec, task_p, task_q)
    # housing below the lid; its front face at x = 0.058 leaves an 8 mm overhang of the lid
    world_geom(
        wp,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.034, 0.04, 0.015],
        pos=[0.024, 0, -0.019],
        rgba=[0.9, 0.9, 0.9, 1],
        name="housing",
    )
    lid = wp.add_body(name="lid")
    hinge = lid.add_joint(name="lid_hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0])
    hinge.range = [-math.radians(80), 0.0]
    hinge.frictionloss = s["hinge_friction_nm"]
    hinge.damping = [0.002, 0.0, 0.0]  # MuJoCo 4: a 3-vector, [d, 0, 0] for plain damping
    hinge.armature = 1e-5
    stiff_friction(hinge)
    world_geom(
        lid,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.033, 0.035, 0.002],
        pos=[0.033, 0, -0.002],
        rgba=[0.3, 0.5, 0.8, 1],
        mass=0.02,
        name="lid_plate",
        friction=[0.3, 0.001, 1e-5],
    )
    start = np.array([0.062 + 0.03, 0.0, -0.0075])  # 30 mm in front of the gap, at its height
    # the lever comes in from the front and above, 45° down along the task x axis
    # (and rolled half a turn about its own axis, which the round nose does not mind, to keep
    # joint 7 away from its limit)
    tilt = quat_mul(
        quat_mul(quat_exp(np.array([0.0, 0.5 * math.radians(45.0), 0.0])), Q_TOOL_DOWN),
        np.array([0.0, 0.0, 0.0, 1.0]),
    )
    posture = READY_POSE.copy()
    model, scene = finish_scene(
        "lever", spec, tool, s, task_p, task_q, start, quat_to_matrix(tilt), posture, LeverScene
    )
    lever = scene
    lever.snap_torque = s["snap_torque_nm"]
    lever.snap_angle = math.radians(s["snap_angle_deg"])
    lever.lid_qpos = int(model.joint("lid_hinge").qposadr[0])
    lever.lid_dof = int(model.joint("lid_hinge").dofadr[0])
    qa = lever.lid_qpos
    lever.metric_functions["lid_angle"] = lambda d: -d.qpos[qa]
    return lever
