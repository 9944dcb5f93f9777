"""The ``surface`` scene: a plain plate (a table top, a panel) to press, wipe or polish, whose
stiffness, damping and friction are settings.

Contact model: the plate is a rigid box on a slide joint along its normal (the task frame's z),
held by a spring of ``stiffness_n_m`` [N/m] and a damper of ``damping_ns_m`` [N s/m] (MuJoCo's
joint ``stiffness`` and ``damping``), its weight compensated (``gravcomp``) so that it rests with
its top at the task origin at any inclination. The tool–plate contact itself is made nearly
hard (solref 2 ms, critically damped; solimp 0.99–0.999 over 0.5 mm), so that the stiffness the
tool feels is the setting: the spring in series with the contact's own compliance, which a test
bounds (``tests/sim/test_surface.py``). The setting is a spring, not MuJoCo's soft contact,
because a soft contact's stiffness in newtons per metre depends on the effective mass at the
contact (the arm's configuration) and the impedance, while a spring's is what it says. The
plate does not move along its surface: friction acts as on a fixed plate, with the coefficient
``friction_coefficient`` × ``friction_scale`` (the tool's ball tip has the contact's priority).

The tool is a ball-ended probe (radius :data:`TIP_RADIUS`): its tip frame, the skill's tool
tip, is the ball's centre, so it touches the plate with the tip :data:`TIP_RADIUS` above it.

Metrics (:data:`tactile_dsl.scene_catalog.SCENES`): ``contact_force`` [N], the true normal force
between the tool and the plate, from MuJoCo's contacts (the ground truth beside the measured
wrench); ``contact_path`` [m], the path length the tip has slid along the plate while touching
it (for wiping and polishing); ``plate_deflection`` [m], how far the plate is pressed in.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ...compiled import ToolModel
from ...geometry import quat_to_matrix
from ...robot.panda import mujoco_panda_spec
from ..table import READY_POSE
from .base import (
    Q_TOOL_DOWN,
    Scene,
    TaskPose,
    add_workpiece,
    default_task_pose,
    finish_scene,
    world_geom,
)

__all__ = [
    "CONTACT_GAP_M",
    "CONTACT_SOLIMP",
    "CONTACT_SOLREF",
    "TIP_RADIUS",
    "SurfaceScene",
    "build",
]

TIP_RADIUS = 0.005  # the probe's ball [m]
PLATE_THICKNESS = 0.01  # [m]
PLATE_MASS = 0.2  # [kg]: with 1e4 N/m a 36 Hz mode, well inside the 1 kHz loop
CONTACT_SOLREF = (0.002, 1.0)  # the tip–plate contact: time constant [s], damping ratio [-]
CONTACT_SOLIMP = (0.99, 0.999, 0.0005, 0.5, 2.0)  # its impedance (d0, d_width, width [m], ...)
START_HEIGHT = 0.04  # the tip starts this far above the plate [m]
CONDIM = 6


CONTACT_GAP_M = 1e-4  # the ball counts as touching the plate this close to it or in it [m]


class SurfaceScene(Scene):
    """The plate's joint and geom indices, and the state of the slid-path metric."""

    plate_qpos: int = 0
    plate_geom: int = 0
    tool_body: int = 0
    path: float = 0.0  # [m] slid in contact so far

    def track(self, plate_qpos: int, plate_geom: int, tool_body: int) -> None:
        """Set the model's indices and make the metrics' buffers (once, at build)."""
        self.plate_qpos, self.plate_geom, self.tool_body = plate_qpos, plate_geom, tool_body
        self._force_buf = np.zeros(6)  # mj_contactForce's output, in the contact frame
        self._last = np.zeros(2)  # the tip's last position along the plate (task x, y) [m]
        self._touching = False
        self.task_rotation = quat_to_matrix(self.task_quaternion).copy()  # (3, 3) task -> world

    def contact_force(self, d: mujoco.MjData) -> float:
        """The true normal force [N] between the tool and the plate: the normal components of
        their contacts (MuJoCo's contact frame has the normal first), summed."""
        total = 0.0
        m, plate, tool, buf = self.model, self.plate_geom, self.tool_body, self._force_buf
        body = m.geom_bodyid
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if (g1 == plate and body[g2] == tool) or (g2 == plate and body[g1] == tool):
                mujoco.mj_contactForce(m, d, i, buf)
                total += float(buf[0])
        return total

    def extra_physics(self, t: float) -> None:
        # the path slid: the tip's motion along the plate (the task frame's x, y) summed over the
        # steps it touches the plate, before this step and the one before. Touching is read from
        # the geometry (the ball's bottom within CONTACT_GAP_M of the plate's pressed-in top),
        # not from the force, which the solver drops to zero for single steps while sliding
        d = self.data
        p = d.site_xpos[self.tip_site]
        rot = self.task_rotation
        r0 = p[0] - self.task_position[0]
        r1 = p[1] - self.task_position[1]
        r2 = p[2] - self.task_position[2]
        x = rot[0, 0] * r0 + rot[1, 0] * r1 + rot[2, 0] * r2
        y = rot[0, 1] * r0 + rot[1, 1] * r1 + rot[2, 1] * r2
        z = rot[0, 2] * r0 + rot[1, 2] * r1 + rot[2, 2] * r2
        touching = z - TIP_RADIUS - float(d.qpos[self.plate_qpos]) < CONTACT_GAP_M
        if touching and self._touching:
            self.path += math.hypot(x - self._last[0], y - self._last[1])
        self._touching = touching
        self._last[0], self._last[1] = x, y


def build(tool: ToolModel, s: dict[str, float], pose: TaskPose | None) -> SurfaceScene:
    """The surface scene for ``tool`` with the resolved settings ``s``, its task frame at
    ``pose`` or, if None, where the settings put it."""
    mu = s["friction_coefficient"] * s["friction_scale"]
    spec = mujoco_panda_spec(
        tool,
        tip_shape="sphere",
        tip_radius=TIP_RADIUS,
        tip_friction=(mu, 0.001 * mu, 1e-5),
        tip_condim=CONDIM,
    )
    tip = spec.geom("tool_tip_geom")
    tip.solref = list(CONTACT_SOLREF)
    tip.solimp = list(CONTACT_SOLIMP)
    task_p, task_q = pose or default_task_pose(s)
    wp = add_workpiece(spec, task_p, task_q)
    plate = wp.add_body(name="plate")
    plate.mass = PLATE_MASS
    plate.inertia = [1e-3, 1e-3, 1e-3]
    plate.explicitinertial = True
    plate.gravcomp = 1.0  # rests with its top at the task origin at any inclination
    slide = plate.add_joint(name="plate_normal", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    slide.stiffness = [s["stiffness_n_m"], 0.0, 0.0]  # MuJoCo 4: [k, 0, 0] for a plain spring
    slide.damping = [s["damping_ns_m"], 0.0, 0.0]
    slide.springref = 0.0
    world_geom(
        plate,
        name="plate",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.5e-3 * s["length_mm"], 0.5e-3 * s["width_mm"], 0.5 * PLATE_THICKNESS],
        pos=[0, 0, -0.5 * PLATE_THICKNESS],
        rgba=[0.55, 0.6, 0.65, 1],
        friction=[mu, 0.001 * mu, 1e-5],
        condim=CONDIM,
    )
    model, scene = finish_scene(
        "surface",
        spec,
        tool,
        s,
        task_p,
        task_q,
        np.array([0.0, 0.0, START_HEIGHT + TIP_RADIUS]),
        quat_to_matrix(Q_TOOL_DOWN),
        READY_POSE.copy(),
        SurfaceScene,
    )
    scene.track(
        int(model.joint("plate_normal").qposadr[0]),
        int(model.geom("plate").id),
        int(model.body("tool").id),
    )
    qa = scene.plate_qpos
    scene.metric_functions["contact_force"] = scene.contact_force
    scene.metric_functions["contact_path"] = lambda d: scene.path
    scene.metric_functions["plate_deflection"] = lambda d: -float(d.qpos[qa])
    return scene
