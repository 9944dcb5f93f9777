"""A Panda with a tool above a table: the scene of the controller tests and ``tskill bench``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from ..compiled import FloatArray, ToolModel
from ..robot.panda import TIP_FRAME, WORLD_CONAFFINITY, WORLD_CONTYPE, mujoco_panda_spec
from .contact import ContactSensor

__all__ = [
    "READY_POSE",
    "STIFF_FRICTION_SOLIMP",
    "STIFF_FRICTION_SOLREF",
    "TableScene",
    "stiff_friction",
    "table_scene",
]

# Joint angles with the flange pointing straight down in front of the robot [rad].
READY_POSE = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])


STIFF_FRICTION_SOLREF = (0.002, 1.0)  # solref of a dry-friction row: stiff, critically damped
STIFF_FRICTION_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)  # ... and its impedance


def stiff_friction(joint: Any) -> None:
    """Stiff friction rows for a joint with ``frictionloss``: with MuJoCo's defaults dry friction
    creeps below its breakaway torque (SIM_NOTES: 0.1 rad/s at half the threshold)."""
    joint.solref_friction = list(STIFF_FRICTION_SOLREF)
    joint.solimp_friction = list(STIFF_FRICTION_SOLIMP)


@dataclass
class TableScene:
    model: mujoco.MjModel
    data: mujoco.MjData
    sensor: ContactSensor
    tip_site: int
    table_height: float  # z of the table's top [m]


def table_scene(
    tool: ToolModel,
    *,
    gap: float = 0.01,
    q0: FloatArray | None = None,
    joint_friction: float = 0.0,
    friction: tuple[float, float, float] = (0.6, 0.01, 0.0001),
) -> TableScene:
    """The Panda at ``q0`` (default :data:`READY_POSE`) with its tool tip ``gap`` [m] above a
    table; ``joint_friction`` [Nm] adds dry friction to every joint of the plant only."""
    q0 = READY_POSE if q0 is None else np.asarray(q0, float)
    spec = mujoco_panda_spec(tool)
    for joint in spec.joints:
        joint.frictionloss = joint_friction
        stiff_friction(joint)
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:7] = q0
    mujoco.mj_forward(model, data)
    tip = data.site_xpos[model.site(TIP_FRAME).id].copy()
    top = float(tip[2] - gap)
    table = spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX)
    table.size = [0.3, 0.3, 0.02]
    table.pos = [tip[0], tip[1], top - 0.02]
    table.contype, table.conaffinity = WORLD_CONTYPE, WORLD_CONAFFINITY
    table.friction = list(friction)
    table.condim = 6
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:7] = q0
    mujoco.mj_forward(model, data)
    tool_bodies = {model.body("tool").id}
    site = model.site(TIP_FRAME).id
    return TableScene(model, data, ContactSensor(model, tool_bodies, site), site, top)
