"""The simulated Panda as a backend: a MuJoCo scene (:mod:`tactile_dsl.sim.scenes`) stepped once
per written command, gravity left to the controller (``compensates_gravity`` is False)."""

from __future__ import annotations

import mujoco
import numpy as np

from ..compiled import FloatArray
from ..sim.scenes import Scene
from .base import Backend, BackendState

__all__ = ["MuJoCoBackend"]


class MuJoCoBackend(Backend):
    name = "mujoco"
    compensates_gravity = False

    def __init__(self, scene: Scene) -> None:
        super().__init__()
        self.scene = scene
        d = scene.data
        # views of MuJoCo's arrays, made once
        self._qpos, self._qvel = d.qpos[:7], d.qvel[:7]
        self._tau = d.qfrc_actuator[:7]
        self._tip = d.site_xpos[scene.tip_site]
        self._tip_mat = d.site_xmat[scene.tip_site]
        self._ctrl = d.ctrl
        self.dt = float(scene.model.opt.timestep)

    def _start(self) -> None:
        mujoco.mj_forward(self.scene.model, self.scene.data)

    def _read(self, out: BackendState) -> None:
        d = self.scene.data
        out.t = float(d.time)
        out.q[:] = self._qpos
        out.dq[:] = self._qvel
        out.tau_measured[:] = self._tau
        out.ee_position[:] = self._tip
        out.ee_rotation[:] = self._tip_mat.reshape(3, 3)
        self.scene.sensor.read(d, out.wrench)

    def _write(self, tau: FloatArray) -> None:
        sc = self.scene
        sc.before_step(float(sc.data.time))
        self._ctrl[:] = tau
        mujoco.mj_step(sc.model, sc.data)

    def _stop(self) -> None:
        self._ctrl[:] = 0.0

    def hold_torque(self) -> FloatArray:
        out: FloatArray = np.array(self.scene.data.qfrc_bias[:7])
        return out

    def metrics(self) -> dict[str, float]:
        return self.scene.metrics()
