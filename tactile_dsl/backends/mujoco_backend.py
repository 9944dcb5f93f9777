"""The simulated Panda as a backend: a MuJoCo scene (:mod:`tactile_dsl.sim.scenes`) stepped once
per written command, gravity left to the controller (``compensates_gravity`` is False)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from ..compiled import FloatArray
from ..errors import TskillError
from ..sim.scenes import Scene
from .base import Backend, BackendError, BackendState, bind

__all__ = ["MuJoCoBackend"]


class MuJoCoBackend(Backend):
    name = "mujoco"
    compensates_gravity = False

    def __init__(
        self,
        scene: Scene,
        *,
        viewer: bool = False,
        key_callback: Callable[[int], None] | None = None,
    ) -> None:
        """``viewer``: show MuJoCo's passive viewer (needs a display), ``key_callback`` called
        with the key code of each key pressed in it."""
        super().__init__(scene.perceived_position, scene.perceived_quaternion)
        self.scene = scene
        self._viewer = _open_viewer(scene, key_callback) if viewer else None
        self._k = 0
        d = scene.data
        # views of MuJoCo's arrays, made once
        self._qpos, self._qvel = d.qpos[:7], d.qvel[:7]
        self._tau = d.qfrc_actuator[:7]
        self._tip = d.site_xpos[scene.tip_site]
        self._tip_mat = d.site_xmat[scene.tip_site]
        self._ctrl = d.ctrl
        self.dt = float(scene.model.opt.timestep)
        self._estimate = scene.wrench_estimate
        self._friction = scene.joint_friction  # the arm's, the plant's (None: none)
        self._qfrc_arm = d.qfrc_applied[:7]
        # views of MuJoCo's counts of the states it reset for a position, velocity or
        # acceleration that was not finite (or huge): the data's own, updated in place
        w = mujoco.mjtWarning
        self._bad = tuple(
            d.warning[i] for i in (w.mjWARN_BADQPOS, w.mjWARN_BADQVEL, w.mjWARN_BADQACC)
        )
        # the plant's command delay: the torque applied is the one sent n cycles before
        n = round(scene.plant["command_delay_cycles"])
        self._sent = np.zeros((n + 1, 7)) if n > 0 else None
        self._sent_head = 0

    def _connect(self, out: BackendState) -> None:
        mujoco.mj_forward(self.scene.model, self.scene.data)
        self._read(out)

    def _start(self) -> None:
        pass

    def _read(self, out: BackendState) -> None:
        d = self.scene.data
        out.t = float(d.time)
        out.q[:] = self._qpos
        out.dq[:] = self._qvel
        out.tau_measured[:] = self._tau
        out.ee_position[:] = self._tip
        out.ee_rotation[:] = self._tip_mat.reshape(3, 3)
        self.scene.sensor.read(d, out.wrench)
        if self._estimate is not None:  # the robot's estimate of it (the plant's)
            self._estimate.apply(out.wrench)

    def _write(self, tau: FloatArray) -> None:
        sc = self.scene
        sc.before_step(float(sc.data.time))
        sent = self._sent
        if sent is None:
            self._ctrl[:] = tau
        else:  # a ring of the last n + 1 commands; the oldest is applied
            h = self._sent_head
            if self._k == 0:
                sent[:] = tau  # before the first command, the arm was held with it
            sent[h] = tau
            h = h + 1 if h + 1 < len(sent) else 0
            self._sent_head = h
            self._ctrl[:] = sent[h]
        if self._friction is not None:  # from the velocity the step starts from
            self._friction.apply(self._qvel, self._qfrc_arm)
        mujoco.mj_step(sc.model, sc.data)
        bad_pos, bad_vel, bad_acc = self._bad
        if bad_pos.number or bad_vel.number or bad_acc.number:
            what = (
                "position" if bad_pos.number else "velocity" if bad_vel.number else "acceleration"
            )
            raise BackendError(f"the simulation diverged (MuJoCo reset a bad {what})")
        # mj_step leaves the poses at the state it started from: bring them to the new q, as a
        # robot's pose and joint angles are of one instant (the contact wrench stays the step's)
        mujoco.mj_kinematics(sc.model, sc.data)
        self._k += 1
        if self._viewer is not None and self._k % 16 == 0:
            self._viewer.sync()

    def _stop(self) -> None:
        self._ctrl[:] = 0.0
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    @property
    def viewer_running(self) -> bool:
        """False once the viewer's window has been closed (True without a viewer)."""
        return self._viewer is None or bool(self._viewer.is_running())

    def metric_functions(self) -> dict[str, Callable[[], float]]:
        d = self.scene.data
        fns = self.scene.metric_functions
        return {name: bind(fn, d) for name, fn in fns.items()}

    def describe(self) -> dict[str, Any]:
        sc = self.scene
        return {
            "backend": self.name,
            "scene": sc.name,
            "settings": sc.settings,
            "plant": {"name": sc.plant.name, **sc.plant.values},
        }

    def hold_torque(self) -> FloatArray:
        out: FloatArray = np.array(self.scene.data.qfrc_bias[:7])
        return out


def _open_viewer(scene: Scene, key_callback: Callable[[int], None] | None) -> Any:
    import os

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise TskillError(
            "the viewer needs a display (DISPLAY is not set); run without it (record: use a "
            "scripted operator file, e.g. `--operator demos/unscrew.operator.yaml`)"
        )
    import mujoco.viewer

    return mujoco.viewer.launch_passive(scene.model, scene.data, key_callback=key_callback)
