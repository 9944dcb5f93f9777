"""The ``cut`` scene: a material block on a depth slide whose dry friction is the material's
threshold force and whose damping sets the cutting speed: the depth grows only while the blade
presses harder than ``material_threshold_n``. Along the cut the material drags on the blade with
a force that grows with the depth.

Metric (:data:`tactile_dsl.scene_catalog.SCENES`): ``cut_depth`` [m].
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ...compiled import FloatArray, ToolModel
from ...geometry import quat_to_matrix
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

__all__ = ["CutScene", "build"]


class CutScene(Scene):
    """The material's drag along the cut (``drag_per_m`` [N/m] of depth) and the indices of
    the depth slide and the tool body in the model."""

    drag_per_m: float = 0.0
    depth_qpos: int = 0
    tool_body: int = 0
    block_x: tuple[float, float] = (-0.03, 0.09)  # the material's extent along the cut [m]
    _rot9: FloatArray = np.zeros(9)
    _vel6: FloatArray = np.zeros(6)

    def extra_physics(self, t: float) -> None:
        # drag along the cut (task x) growing with the depth, against the blade's motion, at the
        # blade's edge, where the material actually is (the workpiece may have been moved)
        d = self.data
        d.xfrc_applied[self.tool_body] = 0.0
        depth = -d.qpos[self.depth_qpos]
        if depth <= 0.0:
            return
        mujoco.mju_quat2Mat(self._rot9, d.mocap_quat[self.mocap_id])
        rt = self._rot9.reshape(3, 3)
        tip = d.site_xpos[self.sensor.site_id]
        edge = rt.T @ (tip - d.mocap_pos[self.mocap_id])
        # only while the blade's edge (a 1 mm capsule) is in the groove, along the block
        if edge[2] > -depth + 0.0015 or not self.block_x[0] <= edge[0] <= self.block_x[1]:
            return
        mujoco.mj_objectVelocity(
            self.model, d, mujoco.mjtObj.mjOBJ_SITE, self.sensor.site_id, self._vel6, 0
        )
        vx = float(rt[:, 0] @ self._vel6[3:])
        force = (-self.drag_per_m * depth * math.tanh(vx / 0.002)) * rt[:, 0]  # on the blade
        d.xfrc_applied[self.tool_body, :3] = force
        # applied at the body's centre of mass: add the moment of acting at the edge instead
        arm = tip - d.xipos[self.tool_body]
        d.xfrc_applied[self.tool_body, 3:] = np.cross(arm, force)


def build(tool: ToolModel, s: dict[str, float], pose: TaskPose | None) -> CutScene:
    """The cut scene for ``tool`` with the resolved settings ``s``, its task frame at ``pose``
    or, if None, where the settings put it."""
    spec = mujoco_panda_spec(
        tool,
        tip_shape="blade",
        tip_radius=0.001,
        blade_half_length=0.008,
        tip_friction=(0.2 * s["friction_scale"], 0.001, 1e-5),
    )
    task_p, task_q = pose or default_task_pose(s)
    wp = add_workpiece(spec, task_p, task_q)
    block = wp.add_body(name="material")
    depth = block.add_joint(name="cut_depth", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    depth.range = [-0.02, 0.0]
    depth.frictionloss = s["material_threshold_n"]
    depth.damping = [s["material_damping_ns_m"], 0.0, 0.0]
    depth.armature = 0.05
    stiff_friction(depth)
    block.mass = 0.2
    block.inertia = [1e-4, 1e-4, 1e-4]
    block.explicitinertial = True
    block.gravcomp = 1.0  # the block rests on its slide; only the blade pushes it in
    world_geom(
        block,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.06, 0.02, 0.01],
        pos=[0.03, 0, -0.01],
        rgba=[0.7, 0.5, 0.3, 1],
        name="material_top",
        friction=[0.2, 0.001, 1e-5],
    )
    blade_down = Q_TOOL_DOWN
    model, scene = finish_scene(
        "cut",
        spec,
        tool,
        s,
        task_p,
        task_q,
        np.array([0.0, 0.0, 0.03]),
        quat_to_matrix(blade_down),
        READY_POSE.copy(),
        CutScene,
    )
    cut = scene
    cut.drag_per_m = s["drag_n_per_mm"] * 1e3
    cut.depth_qpos = int(model.joint("cut_depth").qposadr[0])
    cut.tool_body = int(model.body("tool").id)
    cut._rot9 = np.zeros(9)
    cut._vel6 = np.zeros(6)
    qa = cut.depth_qpos
    cut.metric_functions["cut_depth"] = lambda d: -d.qpos[qa]
    return cut
