"""What every task scene shares: the built :class:`Scene`, the helpers that build one with MjSpec
around the Panda, and :func:`build_scene`, which finds a scene's builder through the catalogue
(:data:`tactile_dsl.scene_catalog.SCENES`).

Each workpiece hangs from a mocap body whose pose is the skill's task frame, tilted about the
world y axis by ``inclination_deg``: the scene reports that pose to the policy, as perception
would, and moving the mocap body pulls the workpiece away (``--disturb contact-loss@T``).

A scene module (``unscrew``, ``lever``, ``cut``) defines ``build(tool, settings, task_pose) ->
Scene``: it builds its parts under the body of :func:`add_workpiece`, makes the scene with
:func:`finish_scene`, and fills :attr:`Scene.metric_functions` in the order its catalogue entry
lists the metrics. Physics outside MuJoCo's own goes into :meth:`Scene.extra_physics`.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

import mujoco
import numpy as np

from ...compiled import FloatArray, ToolModel
from ...errors import TskillError, did_you_mean
from ...geometry import quat_exp, quat_mul, quat_to_matrix
from ...plant import PLANTS, Plant
from ...robot.ik import solve_ik
from ...robot.panda import (
    TIP_FRAME,
    WORLD_CONAFFINITY,
    WORLD_CONTYPE,
    build_pinocchio,
)
from ...scene_catalog import SCENES, resolve_settings
from ..contact import ContactSensor
from ..plant_physics import JointFriction
from ..wrench_estimate import WrenchEstimate

__all__ = [
    "Q_TOOL_DOWN",
    "WORKPIECE_ORIGIN",
    "MetricFunction",
    "Scene",
    "SceneBuilder",
    "TaskPose",
    "add_workpiece",
    "build_scene",
    "default_task_pose",
    "finish_scene",
    "start_configuration",
    "world_geom",
]

TaskPose = tuple[FloatArray, FloatArray]  # position [m], quaternion (w, x, y, z): world frame
MetricFunction = Callable[[mujoco.MjData], float]  # the scene's data -> a metric [its SI unit]
WORKPIECE_ORIGIN = np.array([0.5, 0.0, 0.2])  # task frame origin before inclination [m]
Q_TOOL_DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # tool z along the task frame's −z


@dataclass
class Scene:
    """A built scene: the MuJoCo model and data, sensing, the task frame and the task state."""

    name: str
    settings: dict[str, float]
    model: mujoco.MjModel
    data: mujoco.MjData
    sensor: ContactSensor
    tip_site: int
    task_position: FloatArray  # (3,) world [m]
    task_quaternion: FloatArray  # (4,) world, (w, x, y, z)
    start_q: FloatArray  # (7,) joint angles of the start pose [rad]
    mocap_id: int
    # metric name -> its value from the scene's data, in the catalogue entry's order and units
    metric_functions: dict[str, MetricFunction] = field(default_factory=dict)
    _disturbances: list[tuple[float, float, float]] = field(default_factory=list)
    # the task frame's pose as perception reports it (the true one unless set)
    perceived_position: FloatArray = field(default_factory=lambda: np.zeros(0))
    perceived_quaternion: FloatArray = field(default_factory=lambda: np.zeros(0))
    # the robot's imperfections, and the wrench estimate they make (None: the exact wrench)
    plant: Plant = field(default_factory=lambda: PLANTS["ideal"])
    wrench_estimate: WrenchEstimate | None = None
    joint_friction: JointFriction | None = None  # the arm's (None: frictionless joints)
    _task_z: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        self._task_z = quat_to_matrix(self.task_quaternion)[:, 2].copy()
        if self.perceived_position.size == 0:
            self.perceived_position = self.task_position.copy()
        if self.perceived_quaternion.size == 0:
            self.perceived_quaternion = self.task_quaternion.copy()

    def metrics(self) -> dict[str, float]:
        """The task state now: each metric of :attr:`metric_functions` in its SI unit (the
        catalogue's :class:`~tactile_dsl.scene_catalog.TaskMetric`)."""
        return {name: float(fn(self.data)) for name, fn in self.metric_functions.items()}

    def schedule_disturbance(
        self, t: float, duration: float = 0.3, distance: float = 0.008
    ) -> None:
        """Pull the workpiece away from the tool by ``distance`` [m] along the task frame's −z at
        time ``t`` [s] (in 50 ms), hold it away for ``duration`` [s], and bring it back over
        1 s, as a hand pulling a part away and setting it down again would."""
        self._disturbances.append((t, duration, distance))

    def before_step(self, t: float) -> None:
        """Scene physics outside MuJoCo's own (the snap-fit detent, the cut's drag) and the
        disturbance; call once before each mj_step at sim time ``t``."""
        self.extra_physics(t)
        if not self._disturbances:
            return
        u = 0.0
        for t0, dur, dist in self._disturbances:
            out, back = 0.05, 1.0
            end = t0 + out + dur + back
            if t0 <= t <= end:
                w = min(1.0, (t - t0) / out, (end - t) / back)
                u = max(u, dist * (0.5 - 0.5 * math.cos(math.pi * max(0.0, w))))  # smooth
        self.data.mocap_pos[self.mocap_id] = self.task_position - u * self._task_z

    def extra_physics(self, t: float) -> None:
        """The scene's own forces and state changes at sim time ``t`` [s], written into
        ``data`` before the step; none here, scenes with extra physics override it."""


def default_task_pose(
    settings: Mapping[str, float], yaw: float = 0.0, reach: float = 0.0
) -> TaskPose:
    """The workpiece turned by ``yaw`` about the vertical, then tilted about the world y axis,
    ``reach`` [m] further from the robot than :data:`WORKPIECE_ORIGIN`."""
    incl = math.radians(settings["inclination_deg"])
    q = quat_mul(
        quat_exp(np.array([0.0, 0.5 * incl, 0.0])), quat_exp(np.array([0.0, 0.0, 0.5 * yaw]))
    )
    return WORKPIECE_ORIGIN + np.array([reach, 0.0, 0.0]), q


def world_geom(body: Any, **kw: Any) -> Any:
    """A geom added to ``body`` (an MjSpec body) that collides with the robot's tool (the
    world's contact type and affinity)."""
    g = body.add_geom(**kw)
    g.contype, g.conaffinity = WORLD_CONTYPE, WORLD_CONAFFINITY
    return g


# a scene module's ``build``: the tool, the resolved settings, the task pose or None (the scene's
# own, from its settings) -> the built scene
SceneBuilder = Callable[[ToolModel, dict[str, float], TaskPose | None], Scene]


def build_scene(
    name: str,
    tool: ToolModel,
    settings: Mapping[str, float] | None = None,
    task_pose: TaskPose | None = None,
) -> Scene:
    """Build scene ``name`` for ``tool`` with ``settings`` overriding the defaults;
    ``task_pose`` (position [m], unit quaternion (w, x, y, z), world frame) places the
    workpiece's task frame there instead of where the scene puts it (its inclination setting
    then has no effect: the pose's orientation is the workpiece's), e.g. where a robot's
    perception found it. The builder is the ``build`` function of the module the catalogue
    names for the scene."""
    entry = SCENES.get(name)
    if entry is None:
        raise TskillError(f"unknown scene '{name}'; {did_you_mean(name, SCENES)}")
    s = resolve_settings(name, settings or {})
    builder: SceneBuilder = importlib.import_module(entry.builder).build
    if task_pose is not None:
        p, q = (np.asarray(v, float) for v in task_pose)
        task_pose = (p.copy(), q / np.linalg.norm(q))
    return builder(tool, s, task_pose)


SceneT = TypeVar("SceneT", bound=Scene)


def finish_scene(
    name: str,
    spec: mujoco.MjSpec,
    tool: ToolModel,
    s: dict[str, float],
    task_p: FloatArray,
    task_q: FloatArray,
    start_local: FloatArray,
    start_rot_local: FloatArray,
    posture: FloatArray,
    cls: type[SceneT],
) -> tuple[mujoco.MjModel, SceneT]:
    """Compile ``spec`` and build the scene of class ``cls``, the arm at its start pose: the
    tool tip at ``start_local`` [m] and rotation ``start_rot_local`` (3, 3), both in the task
    frame (``task_p`` [m], ``task_q`` (w, x, y, z)), reached by IK from ``posture`` (7,) [rad].
    The spec must hold a ``workpiece`` mocap body (:func:`add_workpiece`)."""
    model = spec.compile()
    data = mujoco.MjData(model)
    rt = quat_to_matrix(task_q)
    robot = build_pinocchio(tool)
    q = start_configuration(robot, task_p + rt @ start_local, rt @ start_rot_local, posture)
    data.qpos[:7] = q
    mujoco.mj_forward(model, data)
    site = model.site(TIP_FRAME).id
    scene = cls(
        name,
        s,
        model,
        data,
        ContactSensor(model, {model.body("tool").id}, site),
        site,
        task_p,
        task_q,
        q,
        int(model.body("workpiece").mocapid[0]),
    )
    return model, scene


def start_configuration(
    robot: Any, position: FloatArray, rotation: FloatArray, posture: FloatArray
) -> FloatArray:
    """IK from a few seeds that differ in joint 7 (the tool's yaw); the solution whose joint 7
    sits nearest the middle of its range wins, leaving room to turn either way."""
    best: FloatArray | None = None
    for dq7 in (0.0, -math.pi / 2, math.pi / 2, -math.pi, math.pi):
        seed = posture.copy()
        seed[6] = posture[6] + dq7
        try:
            q = solve_ik(robot, position, rotation, seed, posture=seed)
        except TskillError:
            continue
        if best is None or abs(q[6]) < abs(best[6]):
            best = q
    if best is None:
        raise TskillError("the scene's start pose is out of the Panda's reach")
    return best


def add_workpiece(spec: mujoco.MjSpec, task_p: FloatArray, task_q: FloatArray) -> Any:
    """The ``workpiece`` mocap body at the task frame (``task_p`` [m], ``task_q`` (w, x, y, z)),
    the parent of the scene's fixture and parts."""
    wp = spec.worldbody.add_body(name="workpiece", mocap=True)
    wp.pos = task_p
    wp.quat = task_q
    return wp
