"""``tskill record``: a teleoperated demonstration in a simulated scene (the seed's §4.2).

The operator steers the impedance-controlled Panda as with a haptic device used as a velocity
joystick: each control step the commanded tool velocity (task-frame axes) moves the impedance's
set point, x_d ← x_d + v dt and R_d ← exp([ω]× dt) R_d, with ẋ_d = (v, ω); no force control, so
that any contact force comes from the operator pushing the set point into the workpiece against
the stiffness K_C, as a human does through the device. The robot's motion x and the contact
wrench f are recorded in the run recording's format (``tskill run`` writes the same), together
with a summary (the task state reached) and a plot.

Operators: the scripted one (:mod:`tactile_dsl.teach.operator`), the keyboard in MuJoCo's viewer
where a display exists (:class:`KeyboardOperator`), and a 3D mouse through the optional
``pyspacemouse`` (:class:`SpaceMouseOperator`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import mujoco
import numpy as np

from ..backends.base import Backend, BackendState
from ..compiled import ControllerGains, FloatArray
from ..control.impedance import ControllerInput, ImpedanceController
from ..errors import TskillError
from ..geometry import quat_to_matrix
from ..panda_limits import CONTROL_PERIOD_S as DT
from ..robot.panda import build_pinocchio
from ..run.api import simulation_backend
from ..run.loop import LoopLimits, LoopStats, RunLoop
from ..run.outputs import keep_outputs, save_summary
from ..run.summary import RecordSummary
from ..rundir import RunDirectory
from ..scene_catalog import outcome_of
from ..signals import SignalShield
from ..sim.scenes import Scene, build_scene
from .operator import Command, Operator, load_operator

__all__ = ["KeyboardOperator", "RecordResult", "ScriptedOperator", "SpaceMouseOperator", "record"]

SESSION_LIMIT_S = 900.0  # a session's longest [s]
RAMP_S = 0.25  # the scripted operator changes velocity over this long [s]


class OperatorSource(Protocol):
    """What steers the set point: asked every step for the velocity, given the contact force."""

    labels: list[str]

    def command(self, t: float, force: float) -> tuple[FloatArray, FloatArray, int] | None:
        """(linear [m/s], angular [rad/s], command index) in task axes, or None: done."""


class ScriptedOperator:
    """Plays an operator file's commands; a command with ``until`` ends when its force condition
    holds, and fails the session if it has not after ``max_duration``. From one command to the
    next the velocity changes smoothly over :data:`RAMP_S`, as a hand moves a joystick."""

    def __init__(self, operator: Operator) -> None:
        self.op = operator
        self.commands = operator.commands
        self.labels = [c.label for c in self.commands]
        self._i = 0
        self._t0 = 0.0
        self._held = 0.0  # how long the current command's force condition has held [s]
        self._lin, self._ang = np.zeros(3), np.zeros(3)  # the velocity sent [m/s, rad/s]
        self._lin0, self._ang0 = np.zeros(3), np.zeros(3)  # ... when the command began
        self._mix = np.zeros(3)

    def _done(self, c: Command, elapsed: float, force: float) -> bool:
        if c.duration is not None:
            return elapsed >= c.duration - 0.5 * DT
        met = (c.force_above is not None and force > c.force_above) or (
            c.force_below is not None and force < c.force_below
        )
        self._held = self._held + DT if met else 0.0
        if met and self._held >= c.hold - 0.5 * DT:
            return True
        if elapsed >= c.max_duration:
            cond = (
                f"rise above {c.force_above:g} N"
                if c.force_above is not None
                else f"fall below {c.force_below:g} N"
            )
            raise TskillError(
                f"{self.op.path}:{c.line}: {c.label}: the contact force did not {cond} within "
                f"{c.max_duration:g} s (it is {force:.2f} N): the demonstration did not go as "
                "scripted"
            )
        return False

    def command(self, t: float, force: float) -> tuple[FloatArray, FloatArray, int] | None:
        while self._i < len(self.commands):
            c = self.commands[self._i]
            elapsed = t - self._t0
            if not self._done(c, elapsed, force):
                # a hand moves the joystick over RAMP_S from one velocity to the next
                w = 0.5 - 0.5 * math.cos(math.pi * min(1.0, elapsed / RAMP_S))
                np.multiply(c.linear, w, out=self._lin)
                np.multiply(self._lin0, 1.0 - w, out=self._mix)
                self._lin += self._mix
                np.multiply(c.angular, w, out=self._ang)
                np.multiply(self._ang0, 1.0 - w, out=self._mix)
                self._ang += self._mix
                return self._lin, self._ang, c.index
            self._i += 1
            self._t0 = t
            self._held = 0.0
            self._lin0[:] = self._lin
            self._ang0[:] = self._ang
        return None


# keys of the MuJoCo viewer (GLFW key codes of the letters) -> (axis, sign) of a velocity
_KEYS = {
    ord("W"): ("linear", 0, 1.0),
    ord("S"): ("linear", 0, -1.0),
    ord("A"): ("linear", 1, 1.0),
    ord("D"): ("linear", 1, -1.0),
    ord("R"): ("linear", 2, 1.0),
    ord("F"): ("linear", 2, -1.0),
    ord("Q"): ("angular", 2, 1.0),
    ord("E"): ("angular", 2, -1.0),
}


class KeyboardOperator:
    """The keyboard as the joystick, in MuJoCo's viewer: W/S, A/D, R/F move along the task's x,
    y, z at ``speed`` [m/s]; Q/E turn about its z at ``turn_rate`` [rad/s]; a key pressed again
    stops that axis; space stops all; Backspace ends the session. (The viewer reports key
    presses, not releases, hence the toggles.)"""

    def __init__(self, speed: float = 0.01, turn_rate: float = 0.5) -> None:
        self.speed, self.turn_rate = speed, turn_rate
        self.linear = np.zeros(3)
        self.angular = np.zeros(3)
        self.labels = ["keyboard"]
        self.finished = False
        self.is_open: Callable[[], bool] = lambda: True  # the viewer's window is open
        self._k = 0

    def key(self, keycode: int) -> None:
        if keycode == 32:  # space
            self.linear[:] = 0.0
            self.angular[:] = 0.0
        elif keycode == 259:  # backspace
            self.finished = True
        elif keycode in _KEYS:
            kind, axis, sign = _KEYS[keycode]
            vec = self.linear if kind == "linear" else self.angular
            rate = self.speed if kind == "linear" else self.turn_rate
            vec[axis] = 0.0 if vec[axis] * sign > 0 else sign * rate

    def command(self, t: float, force: float) -> tuple[FloatArray, FloatArray, int] | None:
        self._k += 1
        if self._k % 16 == 0 and not self.is_open():  # the window was closed: done
            self.finished = True
        return None if self.finished else (self.linear, self.angular, 0)


class SpaceMouseOperator:
    """A 3D mouse (3Dconnexion) as the joystick, through the optional ``pyspacemouse`` package
    (``pip install 'tskill[spacemouse]'``; it needs the hidapi library): its deflections x, y,
    z and roll, pitch, yaw in [−1, 1], past a dead band, scaled to at most ``speed`` [m/s] and
    ``turn_rate`` [rad/s] along and about the task axes; its first button ends the session."""

    def __init__(self, speed: float = 0.02, turn_rate: float = 0.5, deadband: float = 0.05) -> None:
        try:
            import pyspacemouse  # type: ignore[import-not-found, unused-ignore]
        except ImportError:
            raise TskillError(
                "the 3D mouse operator needs the optional package pyspacemouse: "
                "pip install 'tskill[spacemouse]' (and the hidapi library)"
            ) from None
        if not pyspacemouse.open():
            raise TskillError("no 3D mouse found (pyspacemouse.open() failed)")
        self._read = pyspacemouse.read
        self.speed, self.turn_rate, self.deadband = speed, turn_rate, deadband
        self.linear = np.zeros(3)
        self.angular = np.zeros(3)
        self.labels = ["3D mouse"]

    def map_state(self, state: Any) -> bool:
        """Set the velocities from a device state; False once its first button is pressed."""
        for vec, names, rate in (
            (self.linear, ("x", "y", "z"), self.speed),
            (self.angular, ("roll", "pitch", "yaw"), self.turn_rate),
        ):
            for i, name in enumerate(names):
                v = float(getattr(state, name))
                v = (
                    0.0
                    if abs(v) < self.deadband
                    else math.copysign((abs(v) - self.deadband) / (1.0 - self.deadband), v)
                )
                vec[i] = rate * max(-1.0, min(1.0, v))
        buttons = list(getattr(state, "buttons", None) or getattr(state, "button", []) or [])
        return not (buttons and buttons[0])

    def command(self, t: float, force: float) -> tuple[FloatArray, FloatArray, int] | None:
        return (self.linear, self.angular, 0) if self.map_state(self._read()) else None


@dataclass(frozen=True)
class RecordResult:
    summary: RecordSummary
    out_dir: Path


def record(
    operator_path: str | Path,
    out_dir: Path,
    *,
    scene_name: str | None = None,
    settings: dict[str, float] | None = None,
    keyboard: bool = False,
    spacemouse: bool = False,
) -> RecordResult:
    """Record a teleoperation session: the scripted operator of ``operator_path`` (or, with
    ``keyboard``, the keyboard in the viewer, with ``spacemouse`` a 3D mouse, the file then
    giving the tool, gains and scene)."""
    op = load_operator(operator_path)
    if scene_name is not None and scene_name != op.scene:
        raise TskillError(
            f"{operator_path}: the operator file is for the {op.scene} scene, not {scene_name}"
        )
    scene = build_scene(op.scene, op.tool, {**op.settings, **(settings or {})})
    source: OperatorSource
    kb = None
    if keyboard:
        kb = KeyboardOperator()
        source = kb
    elif spacemouse:
        source = SpaceMouseOperator()
    else:
        source = ScriptedOperator(op)
    # the backend first (the keyboard's viewer needs a display): a session that cannot start
    # moves no earlier demonstration aside
    backend = simulation_backend(scene, viewer=kb is not None, key_callback=kb.key if kb else None)
    if kb is not None:
        kb.is_open = lambda: backend.viewer_running
    with RunDirectory(out_dir):  # one session at a time; an earlier one moved aside
        return _run_session(op, scene, source, out_dir, backend)


class TeleopCommander:
    """An operator as the run loop's commander (:class:`~tactile_dsl.run.loop.Commander`).

    Each cycle the operator's velocity (task axes) moves the impedance's set point:
    x_d ← x_d + v dt and R_d ← exp([ω]× dt) R_d, with ẋ_d = (v, ω); f_d stays zero (no force
    control: the contact force is the operator pushing the set point into the workpiece). Joint
    7's posture follows the turn about the tool's axis. Recorded rows carry the command's index
    with μ = ρ = 1.
    """

    def __init__(self, source: OperatorSource, task_quaternion: FloatArray) -> None:
        self.source = source
        self.rt = quat_to_matrix(task_quaternion)
        self.reason = ""  # why the session stopped early ("" when the operator finished)
        self._index = 0
        self._q_d = np.zeros(4)  # the set point's orientation (w, x, y, z)
        self._w_body = np.zeros(3)
        self._r_flat = np.zeros(9)
        self._r_mat = self._r_flat.reshape(3, 3)  # a view
        self._v_w, self._w_w, self._step = np.zeros(3), np.zeros(3), np.zeros(3)
        self._q7 = 0.0
        self._turn = 0.0  # turned about the tool's axis since the start [rad]

    @property
    def index(self) -> int:
        return self._index

    @property
    def mu(self) -> int:
        return 1

    @property
    def rho(self) -> float:
        return 1.0

    @property
    def kind(self) -> str:
        return "teleoperation"

    @property
    def applying(self) -> bool:
        return False

    @property
    def activation(self) -> int:
        return self._index

    @property
    def label(self) -> str:
        labels = self.source.labels
        return labels[min(self._index, len(labels) - 1)]

    def start(self, t: float, state: BackendState, quat: FloatArray, inp: ControllerInput) -> None:
        inp.x_d[:] = state.ee_position
        inp.R_d[:] = state.ee_rotation
        self._q_d[:] = quat
        self._q7 = float(state.q[6])
        self._turn = 0.0

    def step(
        self,
        t: float,
        state: BackendState,
        quat: FloatArray,
        force: float,
        inp: ControllerInput,
    ) -> bool:
        try:
            cmd = self.source.command(t, force)
        except TskillError as exc:  # the operator's script did not go as written
            self.reason = str(exc)
            return False
        if cmd is None:
            return False
        linear, angular, self._index = cmd
        v_w, w_w = self._v_w, self._w_w  # (3,) world [m/s], [rad/s]
        np.dot(self.rt, linear, out=v_w)
        np.dot(self.rt, angular, out=w_w)
        inp.v_d[:3] = v_w
        inp.v_d[3:] = w_w
        np.multiply(v_w, DT, out=self._step)
        inp.x_d += self._step
        # R_d ← exp([ω]× dt) R_d, as q_d ← q_d ∗ exp(R_dᵀ ω dt / 2) (body axes)
        np.dot(w_w, inp.R_d, out=self._w_body)
        mujoco.mju_quatIntegrate(self._q_d, self._w_body, DT)
        mujoco.mju_quat2Mat(self._r_flat, self._q_d)
        inp.R_d[:] = self._r_mat
        w0, w1, w2 = w_w.tolist()  # about the tool's axis (R_d's third column): joint 7's share
        r = self._r_flat
        self._turn += (w0 * r[2] + w1 * r[5] + w2 * r[8]) * DT
        inp.q_posture[6] = self._q7 + self._turn
        return True

    def prefetch(self) -> None:
        """Nothing: a joystick's command has no tables."""

    def fail(self, t: float, reason: str) -> None:
        self.reason = reason


def _run_session(
    op: Operator,
    scene: Scene,
    source: OperatorSource,
    out_dir: Path,
    backend: Backend,
) -> RecordResult:
    ctl = ImpedanceController(build_pinocchio(op.tool), op.gains)
    commander = TeleopCommander(source, backend.task_quaternion)

    def header() -> dict[str, Any]:
        return {
            "operator": op.path,
            "operator_sha256": op.sha256,
            "backend": "mujoco",
            "scene": scene.name,
            "settings": scene.settings,
            "primitives": source.labels,
            "kinds": ["teleoperation"] * len(source.labels),
            "task_frame": {
                "name": "task",
                "position": backend.task_position.tolist(),
                "quaternion": backend.task_quaternion.tolist(),
            },
            "tool": op.script.tool.model_dump(mode="json", exclude_none=True),
            "gains": _gains_dict(op.gains),
            "frame_of_data": "task",
            "dt": DT,
        }

    limits = LoopLimits(
        max_contact_force=op.script.max_contact_force,
        force_name="max_contact_force",
        timeout_s=SESSION_LIMIT_S,
        timeout_reason="the session reached its 15-minute limit",
    )
    shield = SignalShield()
    try:
        stats = RunLoop(
            backend, ctl, commander, limits, header=header, out_dir=out_dir, shield=shield
        ).run()
        summary = _summary(op, scene, backend, commander.reason, stats)
        unsaved = save_summary(out_dir, summary)  # before anything else that can fail
    finally:
        shield.release()  # a second signal: acted on now that the summary is written
    # the plot; any output that failed (the recording on a full disk): RunOutputError
    keep_outputs(out_dir, summary, stats, unsaved, "plot.png")
    if commander.reason:
        raise TskillError(
            f"{op.path}: the demonstration stopped: {commander.reason} (recorded up to "
            f"{stats.sim_time_s:.3f} s in {out_dir})"
        )
    return RecordResult(summary, out_dir)


def _summary(
    op: Operator, scene: Scene, backend: Backend, stopped: str, stats: LoopStats
) -> RecordSummary:
    return RecordSummary(
        operator=op.path,
        backend="mujoco",
        scene=scene.name,
        settings=scene.settings,
        completed=not stopped,
        reason=stopped,
        outcome=outcome_of(backend.metrics()),
        contact_force_n={
            "mean_in_contact": stats.mean_in_contact_n,
            "max": stats.contact_force.max,
        },
        limits={
            "torque_clipped_steps": stats.limits.torque_clipped_steps,
            "torque_rate_clipped_steps": stats.limits.torque_rate_clipped_steps,
            "max_torque_ratio": stats.limits.max_torque_ratio,
        },
        sim_time_s=round(stats.sim_time_s, 4),
        wall_time_s=round(stats.wall_time_s, 3),
        real_time_factor=stats.real_time_factor,
    )


def _gains_dict(g: ControllerGains) -> dict[str, Any]:
    k = [float(v) for v in g.stiffness]
    out: dict[str, Any] = {"stiffness": {"translation": k[:3], "rotation": k[3:]}}
    if g.damping is not None:
        out["damping"] = [float(v) for v in g.damping]
    else:
        out["damping"] = {"ratio": g.damping_ratio}
    return out
