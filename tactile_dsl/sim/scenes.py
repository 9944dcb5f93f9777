"""The task scenes of the seed's three skills, built in code with MjSpec around the Panda.

Each workpiece hangs from a mocap body whose pose is the skill's task frame, tilted about the
world y axis by ``inclination_deg``: the scene reports that pose to the policy, as perception
would, and moving the mocap body pulls the workpiece away (``--disturb contact-loss@T``).

- ``unscrew``: a screw whose rotation (hinge) is coupled to its rise (slide) by the thread pitch,
  through a joint equality (hinge = 2π/pitch · slide, the orientation SIM_NOTES found stiff),
  held by breakaway friction on the hinge. The bit drives it only through torsional friction at
  its flat tip, so without axial force it slips (cam-out). The screw is out after
  ``turns_required`` turns.
- ``lever``: a heat-cost-allocator-like housing whose lid is hinged at its back edge and held by
  a snap fit: a detent torque that holds it shut up to ``snap_angle_deg`` and then gives. The
  lid overhangs the housing's front face, leaving a gap where the lever's nose enters.
- ``cut``: a material block on a depth slide whose dry friction is the material's threshold force
  and whose damping sets the cutting speed: the depth grows only while the blade presses harder
  than ``material_threshold_n``. Along the cut the material drags on the blade with a force that
  grows with the depth.

Settings (``--set scene.NAME=VALUE``) carry their unit in their name; :data:`SCENE_SETTINGS`
lists them with their defaults and meaning.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from ..compiled import FloatArray, ToolModel
from ..errors import TskillError, did_you_mean
from ..geometry import quat_exp, quat_mul, quat_to_matrix
from ..robot.ik import solve_ik
from ..robot.panda import (
    TIP_FRAME,
    WORLD_CONAFFINITY,
    WORLD_CONTYPE,
    build_pinocchio,
    mujoco_panda_spec,
)
from ..scene_catalog import SCENE_SETTINGS, SceneSetting, resolve_settings
from .contact import ContactSensor
from .table import READY_POSE, stiff_friction

__all__ = ["SCENE_SETTINGS", "Scene", "SceneSetting", "build_scene"]

TaskPose = tuple[FloatArray, FloatArray]  # position [m], quaternion (w, x, y, z): world frame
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
    _metric_fns: dict[str, Any] = field(default_factory=dict)
    _disturbances: list[tuple[float, float, float]] = field(default_factory=list)
    # the task frame's position as perception reports it (the true one unless set)
    perceived_position: FloatArray = field(default_factory=lambda: np.zeros(0))
    _task_z: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        self._task_z = quat_to_matrix(self.task_quaternion)[:, 2].copy()
        if self.perceived_position.size == 0:
            self.perceived_position = self.task_position.copy()

    def metrics(self) -> dict[str, float]:
        """The task state, in SI: screw_turns [turns] and screw_out (1 once the thread has run
        out, else 0), lid_angle [rad], cut_depth [m]."""
        return {name: float(fn(self.data)) for name, fn in self._metric_fns.items()}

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
        self._apply(t)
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

    def _apply(self, t: float) -> None:  # overridden by scenes with extra physics
        pass


def _task_pose(
    settings: Mapping[str, float], yaw: float = 0.0, reach: float = 0.0
) -> tuple[FloatArray, FloatArray]:
    """The workpiece turned by ``yaw`` about the vertical, then tilted about the world y axis,
    ``reach`` [m] further from the robot than :data:`WORKPIECE_ORIGIN`."""
    incl = math.radians(settings["inclination_deg"])
    q = quat_mul(
        quat_exp(np.array([0.0, 0.5 * incl, 0.0])), quat_exp(np.array([0.0, 0.0, 0.5 * yaw]))
    )
    return WORKPIECE_ORIGIN + np.array([reach, 0.0, 0.0]), q


def _world_geom(body: Any, **kw: Any) -> Any:
    g = body.add_geom(**kw)
    g.contype, g.conaffinity = WORLD_CONTYPE, WORLD_CONAFFINITY
    return g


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
    perception found it."""
    if name not in SCENE_SETTINGS:
        raise TskillError(f"unknown scene '{name}'; {did_you_mean(name, SCENE_SETTINGS)}")
    s = resolve_settings(name, settings or {})
    builder = {"unscrew": _unscrew, "lever": _lever, "cut": _cut}[name]
    if task_pose is not None:
        p, q = (np.asarray(v, float) for v in task_pose)
        task_pose = (p.copy(), q / np.linalg.norm(q))
    return builder(tool, s, task_pose)


def _finish(
    name: str,
    spec: mujoco.MjSpec,
    tool: ToolModel,
    s: dict[str, float],
    task_p: FloatArray,
    task_q: FloatArray,
    start_local: FloatArray,
    start_rot_local: FloatArray,
    posture: FloatArray,
    cls: type[Scene] = Scene,
) -> tuple[mujoco.MjModel, Scene]:
    model = spec.compile()
    data = mujoco.MjData(model)
    rt = quat_to_matrix(task_q)
    robot = build_pinocchio(tool)
    q = _start_configuration(robot, task_p + rt @ start_local, rt @ start_rot_local, posture)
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


def _start_configuration(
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


def _workpiece(spec: mujoco.MjSpec, task_p: FloatArray, task_q: FloatArray) -> Any:
    wp = spec.worldbody.add_body(name="workpiece", mocap=True)
    wp.pos = task_p
    wp.quat = task_q
    return wp


class _UnscrewScene(Scene):
    turns_required: float = 0.0
    out: bool = False  # the thread has run out: the screw is loose
    turn_qpos: int = 0
    turn_dof: int = 0
    rise_joint: int = 0
    rise_qpos: int = 0
    thread_eq: int = 0

    def _apply(self, t: float) -> None:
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


def _unscrew(tool: ToolModel, s: dict[str, float], pose: TaskPose | None) -> Scene:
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
    task_p, task_q = pose or _task_pose(s)
    wp = _workpiece(spec, task_p, task_q)
    pitch = s["pitch_mm"] * 1e-3
    # the fixture: a plate with the screw hole, its top 1 mm below the head's
    _world_geom(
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
    head = _world_geom(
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
    eq = spec.add_equality(
        type=mujoco.mjtEq.mjEQ_JOINT, name="thread", name1="screw_turn", name2="screw_rise"
    )
    eq.data[:5] = [0.0, 2.0 * math.pi / pitch, 0.0, 0.0, 0.0]
    # the bit starts turned 1.2 rad clockwise about the screw axis, so that joint 7 (±2.9 rad)
    # has room for a counter-clockwise stroke of 2.6 rad
    start_rot = quat_to_matrix(quat_mul(quat_exp(np.array([0.0, 0.0, -0.6])), Q_TOOL_DOWN))
    model, scene = _finish(
        "unscrew",
        spec,
        tool,
        s,
        task_p,
        task_q,
        np.array([0.0, 0.0, 0.04]),
        start_rot,
        READY_POSE.copy(),
        _UnscrewScene,
    )
    assert isinstance(scene, _UnscrewScene)
    turn = model.joint("screw_turn")
    scene.turns_required = s["turns_required"]
    scene.turn_qpos, scene.turn_dof = int(turn.qposadr[0]), int(turn.dofadr[0])
    scene.rise_joint = int(model.joint("screw_rise").id)
    scene.rise_qpos = int(model.joint("screw_rise").qposadr[0])
    scene.thread_eq = int(model.equality("thread").id)
    scene._metric_fns["screw_turns"] = scene.screw_turns
    scene._metric_fns["screw_out"] = lambda d: 1.0 if scene.out else 0.0
    return scene


class _LeverScene(Scene):
    snap_torque: float = 0.0
    snap_angle: float = 0.0
    lid_qpos: int = 0
    lid_dof: int = 0

    def _apply(self, t: float) -> None:
        # the snap fit's detent: holds the lid shut with up to snap_torque, fading to nothing
        # over the first snap_angle of opening (opening is a negative hinge angle)
        angle = -self.data.qpos[self.lid_qpos]
        hold = self.snap_torque * max(0.0, 1.0 - angle / self.snap_angle) if angle > 0 else 0.0
        self.data.qfrc_applied[self.lid_dof] = hold


def _lever(tool: ToolModel, s: dict[str, float], pose: TaskPose | None) -> Scene:
    spec = mujoco_panda_spec(
        tool,
        tip_shape="sphere",
        tip_radius=0.003,
        tip_friction=(0.3 * s["friction_scale"], 0.001, 1e-5),
    )
    # the housing's front faces the robot
    task_p, task_q = pose or _task_pose(s, yaw=math.pi, reach=0.12)
    wp = _workpiece(spec, task_p, task_q)
    # housing below the lid; its front face at x = 0.058 leaves an 8 mm overhang of the lid
    _world_geom(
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
    _world_geom(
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
    model, scene = _finish(
        "lever", spec, tool, s, task_p, task_q, start, quat_to_matrix(tilt), posture, _LeverScene
    )
    assert isinstance(scene, _LeverScene)
    lever = scene
    lever.snap_torque = s["snap_torque_nm"]
    lever.snap_angle = math.radians(s["snap_angle_deg"])
    lever.lid_qpos = int(model.joint("lid_hinge").qposadr[0])
    lever.lid_dof = int(model.joint("lid_hinge").dofadr[0])
    qa = lever.lid_qpos
    lever._metric_fns["lid_angle"] = lambda d: -d.qpos[qa]
    return lever


class _CutScene(Scene):
    drag_per_m: float = 0.0
    depth_qpos: int = 0
    tool_body: int = 0
    block_x: tuple[float, float] = (-0.03, 0.09)  # the material's extent along the cut [m]
    _rot9: FloatArray = np.zeros(9)
    _vel6: FloatArray = np.zeros(6)

    def _apply(self, t: float) -> None:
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


def _cut(tool: ToolModel, s: dict[str, float], pose: TaskPose | None) -> Scene:
    spec = mujoco_panda_spec(
        tool,
        tip_shape="blade",
        tip_radius=0.001,
        blade_half_length=0.008,
        tip_friction=(0.2 * s["friction_scale"], 0.001, 1e-5),
    )
    task_p, task_q = pose or _task_pose(s)
    wp = _workpiece(spec, task_p, task_q)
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
    _world_geom(
        block,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.06, 0.02, 0.01],
        pos=[0.03, 0, -0.01],
        rgba=[0.7, 0.5, 0.3, 1],
        name="material_top",
        friction=[0.2, 0.001, 1e-5],
    )
    blade_down = Q_TOOL_DOWN
    model, scene = _finish(
        "cut",
        spec,
        tool,
        s,
        task_p,
        task_q,
        np.array([0.0, 0.0, 0.03]),
        quat_to_matrix(blade_down),
        READY_POSE.copy(),
        _CutScene,
    )
    assert isinstance(scene, _CutScene)
    cut = scene
    cut.drag_per_m = s["drag_n_per_mm"] * 1e3
    cut.depth_qpos = int(model.joint("cut_depth").qposadr[0])
    cut.tool_body = int(model.body("tool").id)
    cut._rot9 = np.zeros(9)
    cut._vel6 = np.zeros(6)
    qa = cut.depth_qpos
    cut._metric_fns["cut_depth"] = lambda d: -d.qpos[qa]
    return cut
