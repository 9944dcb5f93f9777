"""The ``unscrew`` scene: a screw whose rotation (hinge) is coupled to its rise (slide) by the
thread pitch (a fixed tendon slide − pitch/2π · hinge, held at zero by a hard equality), held by
breakaway friction on the hinge. The bit drives it only through torsional friction at its flat
tip, so without axial force it slips (cam-out). After ``turns_required`` turns the thread runs out
and the screw comes loose.

Metrics (:data:`tactile_dsl.scene_catalog.SCENES`): ``screw_turns`` [turns], ``screw_out`` [-].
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

__all__ = ["UnscrewScene", "build"]


class UnscrewScene(Scene):
    """The screw's state (``out``) and the indices of its joints and thread in the model."""

    turns_required: float = 0.0
    out: bool = False  # the thread has run out: the screw is loose
    turn_qpos: int = 0
    turn_dof: int = 0
    rise_joint: int = 0
    rise_qpos: int = 0
    thread_eq: int = 0

    def extra_physics(self, t: float) -> None:
        # the thread runs out after turns_required turns: the screw comes loose, no longer
        # rising with the turn, held only by its head's friction on the plate (a tenth of the
        # breakaway torque); it can be lifted out, not pushed back in
        d, m = self.data, self.model
        if self.out or d.qpos[self.turn_qpos] < 2.0 * math.pi * self.turns_required:
            return
        self.out = True
        d.eq_active[self.thread_eq] = 0
        m.dof_frictionloss[self.turn_dof] *= 0.1
        # the stop 1 µm above the screw's height, so that it acts from this very step (a
        # limit exactly at the height engages a step late, after the pressed screw dropped)
        height = float(d.qpos[self.rise_qpos]) + 1e-6
        m.jnt_range[self.rise_joint] = [height, height + 0.03]

    def screw_turns(self, d: mujoco.MjData) -> float:
        """Turns made in the thread [turns]: once it has run out, turning the loose screw further
        (or dragging it back) unscrews nothing, and the count stays at turns_required."""
        if self.out:
            return self.turns_required
        return float(d.qpos[self.turn_qpos]) / (2.0 * math.pi)


def build(tool: ToolModel, s: dict[str, float], pose: TaskPose | None) -> UnscrewScene:
    """The unscrew scene for ``tool`` with the resolved settings ``s``, its task frame at ``pose``
    or, if None, where the settings put it."""
    spec = mujoco_panda_spec(
        tool,
        tip_shape="flat",
        tip_radius=0.0035,
        tip_friction=(
            1.0 * s["friction_scale"],
            s["torsional_friction_m"] * s["friction_scale"],
            1e-4,
        ),
    )
    task_p, task_q = pose or default_task_pose(s)
    wp = add_workpiece(spec, task_p, task_q)
    pitch = s["pitch_mm"] * 1e-3
    # the fixture: a plate with the screw hole, its top 1 mm below the head's
    world_geom(
        wp,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.04, 0.04, 0.005],
        pos=[0, 0, -0.006],
        rgba=[0.6, 0.6, 0.65, 1],
    )
    screw = wp.add_body(name="screw")
    slide = screw.add_joint(name="screw_rise", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    slide.range = [-0.0005, pitch * s["turns_required"] + 0.002]
    # a hard stop (the default limit is soft: the bit's press sank a loose screw 1.5 mm)
    slide.solref_limit = [0.002, 1.0]
    slide.solimp_limit = [0.9999, 0.9999, 0.001, 0.5, 2.0]
    hinge = screw.add_joint(name="screw_turn", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    hinge.frictionloss = s["breakaway_torque_nm"]
    hinge.armature = 1e-5
    stiff_friction(hinge)
    slide.armature = 1e-3
    screw.mass = 0.005
    screw.inertia = [2e-7, 2e-7, 2e-7]
    screw.explicitinertial = True
    head = world_geom(
        screw,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.0045, 0.0015, 0],
        pos=[0, 0, -0.0015],
        rgba=[0.8, 0.7, 0.2, 1],
        condim=6,
        name="screw_head",
    )
    head.friction = [1.0, 0.01, 1e-4]
    # a stiff, nearly hard contact: the default one lets the bit sink 1 mm into the head and
    # creep round it well below the torsional friction limit. The tip has the higher priority,
    # so its parameters are the contact's.
    tip = spec.geom("tool_tip_geom")
    tip.solref = [0.004, 1.0]
    tip.solimp = [0.99, 0.999, 0.0005, 0.5, 2.0]
    # the thread: a fixed tendon rise − pitch/2π · turn [m] held at zero by an equality. MuJoCo
    # softens a constraint by R = (1 − d)/d times its estimate of the row's inverse inertia, for a
    # tendon J M⁻¹ Jᵀ (exact), for a joint equality the two joints' own sum, blind to the pitch
    # coefficient: as a joint equality the thread was either far stiffer than solimp says (turn =
    # 2π/pitch · rise: the solver stopped short on some steps and the screw sank under the
    # pressed bit in one step, a spike) or far softer (rise = pitch/2π · turn; numbers in
    # docs/notes/unscrew-thread.md)
    thread = spec.add_tendon(name="thread")
    thread.wrap_joint("screw_rise", 1.0)
    thread.wrap_joint("screw_turn", -pitch / (2.0 * math.pi))
    eq = spec.add_equality(type=mujoco.mjtEq.mjEQ_TENDON, name="thread", name1="thread")
    # a hard coupling (the default one, soft, let an off-centre bit's press sink the screw
    # tens of µm in a few steps and jerk it back, which the bit felt as spikes of tens of N)
    eq.solref = [0.002, 1.0]
    eq.solimp = [0.9999, 0.9999, 0.001, 0.5, 2.0]
    # the bit starts turned 1.2 rad clockwise about the screw axis, so that joint 7 (±2.9 rad)
    # has room for a counter-clockwise stroke of 2.6 rad
    start_rot = quat_to_matrix(quat_mul(quat_exp(np.array([0.0, 0.0, -0.6])), Q_TOOL_DOWN))
    model, scene = finish_scene(
        "unscrew",
        spec,
        tool,
        s,
        task_p,
        task_q,
        np.array([0.0, 0.0, 0.04]),
        start_rot,
        READY_POSE.copy(),
        UnscrewScene,
    )
    turn = model.joint("screw_turn")
    scene.turns_required = s["turns_required"]
    scene.turn_qpos, scene.turn_dof = int(turn.qposadr[0]), int(turn.dofadr[0])
    scene.rise_joint = int(model.joint("screw_rise").id)
    scene.rise_qpos = int(model.joint("screw_rise").qposadr[0])
    scene.thread_eq = int(model.equality("thread").id)
    scene.metric_functions["screw_turns"] = scene.screw_turns
    scene.metric_functions["screw_out"] = lambda d: 1.0 if scene.out else 0.0
    return scene
