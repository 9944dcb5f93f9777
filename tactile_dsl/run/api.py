"""The run API: a skill file, its options, a summary back.

:func:`run_skill` is what ``tskill run`` calls and what a worker process of a sweep calls: it
compiles the file with its overrides, builds its scene, chooses the backend
(:func:`open_backend`, with :func:`simulation_backend` the only place a concrete backend is
chosen: the MuJoCo scene, or a Panda through pylibfranka after a passed preflight), runs the
loop and returns the typed :class:`~tactile_dsl.run.summary.RunSummary` inside a
:class:`~tactile_dsl.run.skill.RunResult`.
"""

from __future__ import annotations

import dataclasses
import socket
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..backends.base import Backend
from ..compiled import CompiledSkill
from ..errors import TskillError
from ..language.compiler import load_skill
from ..plant import Plant, mass_errors, perceived_pose, plant_named
from ..scene_catalog import SCENE_NAMES, resolve_settings
from ..sim.plant_physics import JointFriction, set_mass_errors
from ..sim.scenes import Scene, build_scene
from ..sim.wrench_estimate import WrenchEstimate
from .loop import Progress
from .options import RunOptions, split_run_overrides
from .preflight_record import require_preflight
from .skill import RunResult, run_on_backend

if TYPE_CHECKING:
    from ..backends.mujoco_backend import MuJoCoBackend

__all__ = ["CheckedRun", "check_run", "open_backend", "prepare", "run_skill", "simulation_backend"]


@dataclasses.dataclass(frozen=True)
class CheckedRun:
    """What :func:`check_run` found: the compiled skill, its scene's settings (the file's with
    the overrides) and the plant."""

    skill: CompiledSkill
    scene: str
    settings: dict[str, float]
    plant: Plant


def check_run(path: str | Path, options: RunOptions) -> CheckedRun:
    """Compile the skill with the options' overrides and check its scene settings and plant
    knobs, without building anything (raises for the user's mistakes, naming the file, line
    and field or the override)."""
    params, scene_overrides, plant_overrides = split_run_overrides(options.overrides)
    skill = load_skill(path, params)
    if skill.scene is None:
        raise TskillError(
            f"{path}: the skill names no simulated scene; add 'simulation: {{scene: NAME}}' "
            f"(NAME one of {', '.join(SCENE_NAMES)}) to run it on the MuJoCo backend"
        )
    settings = {**skill.scene_settings, **scene_overrides}
    resolve_settings(skill.scene, settings)
    plant = plant_named(options.plant or skill.plant or "ideal").with_values(plant_overrides)
    return CheckedRun(skill, skill.scene, settings, plant)


def prepare(path: str | Path, options: RunOptions) -> tuple[CompiledSkill, Scene]:
    """Compile the skill and build its scene (raises for the user's mistakes)."""
    checked = check_run(path, options)
    skill, plant = checked.skill, checked.plant
    pose = None
    if options.task_pose is not None:
        pose = (np.array(options.task_pose[:3]), np.array(options.task_pose[3:]))
    scene = build_scene(checked.scene, skill.tool, checked.settings, pose)
    scene.plant = plant
    # the plant's physics: friction in the arm's joints, which the controller does not know
    if plant["joint_friction_scale"] > 0.0:
        scene.joint_friction = JointFriction(plant["joint_friction_scale"])
    if not plant.ideal:
        # the seed draws every random part of the plant, in this order: the perceived pose
        # (the workpiece stays where it is; only what the policy is told changes), then the
        # wrench estimate's bias directions and noise
        rng = np.random.default_rng(options.seed)
        scene.perceived_position, scene.perceived_quaternion = perceived_pose(
            plant, scene.task_position, scene.task_quaternion, rng
        )
        scene.wrench_estimate = WrenchEstimate(plant, rng)
        # ... then the masses (a generator of its own: the estimate draws its noise from rng
        # while the run goes on)
        set_mass_errors(scene.model, mass_errors(plant, np.random.default_rng([options.seed, 1])))
    return skill, scene


def simulation_backend(
    scene: Scene, *, viewer: bool = False, key_callback: Callable[[int], None] | None = None
) -> MuJoCoBackend:
    """The simulated Panda in ``scene`` (``viewer``: MuJoCo's viewer, which calls
    ``key_callback`` with each key pressed in it)."""
    from ..backends.mujoco_backend import MuJoCoBackend

    return MuJoCoBackend(scene, viewer=viewer, key_callback=key_callback)


def open_backend(
    path: str | Path, skill: CompiledSkill, scene: Scene, options: RunOptions
) -> Backend:
    """The backend ``options`` ask for: the MuJoCo scene, or (``options.robot``) a Panda
    through pylibfranka, refused unless a preflight of the same file, parameters and task pose
    passed and the simulation's own options are left out."""
    for t in options.disturb_at:
        scene.schedule_disturbance(t)
    robot = options.robot
    if robot is None:
        return simulation_backend(scene, viewer=options.viewer)
    from ..backends import franka_standin
    from ..backends.base import bind
    from ..backends.franka_backend import FrankaBackend, collision_thresholds
    from ..robot.panda import build_pinocchio

    lim = skill.limits
    thresholds = collision_thresholds(lim.max_contact_force, lim.reflex_force)
    if robot.simulated:
        franka_standin.serve(robot.address, scene, build_pinocchio(skill.tool))
        d = scene.data
        return FrankaBackend(
            robot.address,
            skill.tool,
            thresholds=thresholds,
            franka=franka_standin,
            task_position=scene.perceived_position,
            task_quaternion=scene.perceived_quaternion,
            metrics={name: bind(fn, d) for name, fn in scene.metric_functions.items()},
            dynamics=robot.dynamics,
            wrench_sign=robot.wrench_sign,
            start_q=scene.start_q,
        )
    assert robot.task_pose is not None
    return FrankaBackend(
        robot.address,
        skill.tool,
        thresholds=thresholds,
        task_position=np.array(robot.task_pose[:3]),
        task_quaternion=np.array(robot.task_pose[3:]),
        dynamics=robot.dynamics,
        wrench_sign=robot.wrench_sign,
        start_q=scene.start_q,  # where the preflight started the arm (at this task pose)
    )


def _check_robot_options(path: str | Path, options: RunOptions) -> RunOptions:
    """Refuse what a robot run cannot take; require its preflight. Returns the options with
    the scene built at the robot's task pose (where the preflight started the arm, and, for
    the stand-in, its workpiece where it is said to be)."""
    robot = options.robot
    assert robot is not None
    if options.plant is not None or any(o.startswith("plant.") for o in options.overrides):
        raise TskillError(
            "--plant and --set plant.* choose the simulated robot's imperfections; a robot "
            "(and its stand-in, which simulates the ideal plant) has its own"
        )
    if options.control != "framework":
        raise TskillError(
            "--baseline impedance is the simulation's comparison with the seed's Fig. 5; a "
            "robot runs the framework only (its preflight checks that law)"
        )
    if not robot.simulated:
        if any(o.startswith("scene.") for o in options.overrides):
            raise TskillError(
                "--set scene.* changes the simulation only: on a robot the preflight must see "
                "the world the robot works in (use the skill's own simulation settings)"
            )
        if options.disturb_at or options.viewer:
            raise TskillError("--disturb and --viewer belong to the simulation, not to a robot")
        if robot.task_pose is None:
            raise TskillError(
                "--task-pose x,y,z,qw,qx,qy,qz is needed on a robot: the workpiece's task frame "
                "in the robot's base frame, as perception or a calibration gives it"
            )
    # the loop's timing matters where a real robot's 1 kHz cycle waits for it, not for the
    # stand-in, which waits for the loop
    host = None if robot.simulated else socket.gethostname()
    require_preflight(path, options.overrides, options.feedforward, robot.task_pose, host)
    if robot.task_pose is not None:
        options = dataclasses.replace(options, task_pose=robot.task_pose)
    return options


def run_skill(
    path: str | Path,
    options: RunOptions | None = None,
    progress: Callable[[Progress], None] | None = None,
) -> RunResult:
    """Run a skill file where ``options`` say (the simulated Panda by default); the summary
    says whether it met its criterion. Raises :class:`~tactile_dsl.errors.TskillError` for the
    user's mistakes (nothing has moved then), and its
    :class:`~tactile_dsl.run.outputs.RunOutputError` when an output failed once the run had
    started (the robot stopped; the summary kept in it)."""
    options = options or RunOptions()
    if options.robot is not None:
        options = _check_robot_options(path, options)
    skill, scene = prepare(path, options)
    backend = open_backend(path, skill, scene, options)
    return run_on_backend(path, skill, backend, options, progress)
