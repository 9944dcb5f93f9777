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

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Protocol

import mujoco
import numpy as np

from ..backends.base import bind
from ..compiled import ControllerGains, FloatArray
from ..control.impedance import ControllerInput, ImpedanceController
from ..errors import TskillError
from ..geometry import quat_to_matrix
from ..recording import BASE_COLUMNS, RECORDING_NAME, RecordingWriter
from ..robot.panda import build_pinocchio
from ..runner import NONFINITE_ABORT_STEPS, OVER_LIMIT_STEPS, RowWriter
from ..scene_catalog import outcome_of
from ..sim.scenes import Scene, build_scene
from .operator import Command, Operator, load_operator

__all__ = ["KeyboardOperator", "RecordResult", "ScriptedOperator", "SpaceMouseOperator", "record"]

DT = 1e-3
RATE_HZ = 1000.0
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
                self._lin += (1.0 - w) * self._lin0
                np.multiply(c.angular, w, out=self._ang)
                self._ang += (1.0 - w) * self._ang0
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
    summary: dict[str, Any]
    out_dir: Path


def record(
    operator_path: str | Path,
    out_dir: Path,
    *,
    scene_name: str | None = None,
    settings: dict[str, float] | None = None,
    keyboard: bool = False,
    spacemouse: bool = False,
    force: bool = False,
    progress: Callable[[float, float, str], None] | None = None,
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
    viewer = None
    if keyboard:
        kb = KeyboardOperator()
        viewer = _open_keyboard_viewer(scene, kb)
        source = kb
    elif spacemouse:
        source = SpaceMouseOperator()
    else:
        source = ScriptedOperator(op)
    if (out_dir / RECORDING_NAME).exists() and not force:
        raise TskillError(
            f"{out_dir}: holds a recording already; give another --out, or --force to replace it"
        )
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise TskillError(f"{out_dir}: cannot create the directory: {exc.strerror}") from None
    return _Session(op, scene, source, out_dir, viewer, progress).run()


def _open_keyboard_viewer(scene: Scene, kb: KeyboardOperator) -> Any:
    import os

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise TskillError(
            "the keyboard operator needs a display (DISPLAY is not set); use a scripted operator "
            "file (`--operator demos/unscrew.operator.yaml`) here"
        )
    import mujoco.viewer

    return mujoco.viewer.launch_passive(scene.model, scene.data, key_callback=kb.key)


class _Session:
    def __init__(
        self,
        op: Operator,
        scene: Scene,
        source: OperatorSource,
        out_dir: Path,
        viewer: Any,
        progress: Callable[[float, float, str], None] | None,
    ) -> None:
        self.op, self.scene, self.source, self.out = op, scene, source, out_dir
        self.viewer, self.progress = viewer, progress
        self.ctl = ImpedanceController(build_pinocchio(op.tool), op.gains)

    def _header(self) -> dict[str, Any]:
        sc, op = self.scene, self.op
        return {
            "operator": op.path,
            "operator_sha256": op.sha256,
            "backend": "mujoco",
            "scene": sc.name,
            "settings": sc.settings,
            "primitives": self.source.labels,
            "kinds": ["teleoperation"] * len(self.source.labels),
            "task_frame": {
                "name": "task",
                "position": sc.perceived_position.tolist(),
                "quaternion": sc.task_quaternion.tolist(),
            },
            "tool": op.script.tool.model_dump(mode="json", exclude_none=True),
            "gains": _gains_dict(op.gains),
            "frame_of_data": "task",
            "dt": DT,
        }

    def run(self) -> RecordResult:
        sc, ctl, op = self.scene, self.ctl, self.op
        m, d = sc.model, sc.data
        rt = quat_to_matrix(sc.task_quaternion)
        task_cols = [f"task.{k}" for k in sc.metrics()]
        writer = RecordingWriter(
            self.out / RECORDING_NAME, self._header(), [*BASE_COLUMNS, *task_cols]
        )
        inp = ControllerInput(q=d.qpos[:7], dq=d.qvel[:7])
        inp.q_posture[:] = d.qpos[:7]
        q7 = float(d.qpos[6])
        wrench = np.zeros(6)
        quat = np.zeros(4)
        tip = sc.tip_site
        inp.x_d[:] = d.site_xpos[tip]
        inp.R_d[:] = d.site_xmat[tip].reshape(3, 3)
        d_ = sc.data
        task_state = [bind(fn, d_) for fn in sc.metric_functions.values()]
        frame = SimpleNamespace(
            task_position=sc.perceived_position, task_quaternion=sc.task_quaternion
        )
        rows = RowWriter(writer, frame, ctl, inp, wrench, task_state)
        ctl.reset(d.qfrc_bias[:7].copy())
        dx, local, w_body, r_flat = np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(9)
        q_d = np.zeros(4)
        mujoco.mju_mat2Quat(q_d, d.site_xmat[tip])
        turn = 0.0
        max_force, sum_contact, n_contact = 0.0, 0.0, 0
        over = 0
        limit = op.script.max_contact_force
        n_max = int(900.0 * RATE_HZ)
        wall0 = time.perf_counter()
        k = 0
        stopped = ""
        try:
            for k in range(n_max):
                t = k / RATE_HZ
                sc.before_step(t)
                sc.sensor.read(d, wrench)
                inp.f_ext[:] = wrench
                force = math.sqrt(wrench[0] ** 2 + wrench[1] ** 2 + wrench[2] ** 2)
                max_force = max(max_force, force)
                if force > 1.0:
                    sum_contact += force
                    n_contact += 1
                over = over + 1 if force > limit else 0
                if over >= OVER_LIMIT_STEPS:
                    stopped = (
                        f"the contact force stayed above max_contact_force ({limit:g} N) for "
                        f"{OVER_LIMIT_STEPS} ms at t = {t:.3f} s: {force:.1f} N"
                    )
                    break
                try:
                    cmd = self.source.command(t, force)
                except TskillError as exc:  # the operator's script did not go as written
                    stopped = str(exc)
                    break
                if cmd is None:
                    break
                linear, angular, index = cmd
                v_w = rt @ linear
                w_w = rt @ angular
                inp.v_d[:3] = v_w
                inp.v_d[3:] = w_w
                inp.x_d += v_w * DT
                # R_d ← exp([ω]× dt) R_d, as q_d ← q_d ∗ exp(R_dᵀ ω dt / 2) (body axes)
                np.dot(w_w, inp.R_d, out=w_body)
                mujoco.mju_quatIntegrate(q_d, w_body, DT)
                mujoco.mju_quat2Mat(r_flat, q_d)
                inp.R_d[:] = r_flat.reshape(3, 3)
                turn += float(w_w @ inp.R_d[:, 2]) * DT  # about the tool's axis: joint 7's share
                inp.q_posture[6] = q7 + turn
                tau = ctl.step(inp)
                if ctl.consecutive_nonfinite >= NONFINITE_ABORT_STEPS:
                    stopped = "the controller's inputs were not finite"
                    break
                d.ctrl[:] = tau
                np.subtract(d.site_xpos[tip], sc.perceived_position, out=dx)
                np.dot(dx, rt, out=local)
                mujoco.mju_mat2Quat(quat, d.site_xmat[tip])
                rows.write(t, local, quat, tau, index, 1.0, 1.0)
                mujoco.mj_step(m, d)
                if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
                    stopped = "the simulation diverged (MuJoCo reset a bad acceleration)"
                    break
                if self.viewer is not None and k % 16 == 0:
                    if not self.viewer.is_running():
                        break
                    self.viewer.sync()
                if self.progress is not None and k % 100 == 0:
                    self.progress(
                        t, force, self.source.labels[min(index, len(self.source.labels) - 1)]
                    )
            else:
                stopped = "the session reached its 15-minute limit"
        finally:
            writer.close()
            if self.viewer is not None:
                self.viewer.close()
        wall = time.perf_counter() - wall0
        sim_time = writer.rows_written / RATE_HZ
        outcome = outcome_of(sc.metrics())
        summary = {
            "operator": op.path,
            "backend": "mujoco",
            "scene": sc.name,
            "settings": sc.settings,
            "completed": not stopped,
            "reason": stopped,
            "outcome": outcome,
            "contact_force_n": {
                "mean_in_contact": round(sum_contact / n_contact, 4) if n_contact else 0.0,
                "max": round(max_force, 4),
            },
            "limits": {
                "torque_clipped_steps": ctl.counters.torque_clipped_steps,
                "torque_rate_clipped_steps": ctl.counters.torque_rate_clipped_steps,
                "max_torque_ratio": round(ctl.counters.max_torque_ratio, 4),
            },
            "sim_time_s": round(sim_time, 4),
            "wall_time_s": round(wall, 3),
            "real_time_factor": round(sim_time / wall, 2) if wall > 0 else None,
        }
        (self.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", "utf-8")
        from ..plot import plot_run

        if writer.rows_written >= 2:
            plot_run(self.out, self.out / "plot.png")
        if stopped:
            raise TskillError(
                f"{op.path}: the demonstration stopped: {stopped} (recorded up to "
                f"{sim_time:.3f} s in {self.out})"
            )
        return RecordResult(summary, self.out)


def _gains_dict(g: ControllerGains) -> dict[str, Any]:
    k = [float(v) for v in g.stiffness]
    out: dict[str, Any] = {"stiffness": {"translation": k[:3], "rotation": k[3:]}}
    if g.damping is not None:
        out["damping"] = [float(v) for v in g.damping]
    else:
        out["damping"] = {"ratio": g.damping_ratio}
    return out
