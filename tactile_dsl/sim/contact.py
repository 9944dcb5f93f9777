"""The contact wrench the tool exerts on the world, as an ideal force/torque sensor would see it.

MuJoCo's contact forces (``mj_contactForce``, in each contact's frame) are summed over the
contacts that involve the tool's geoms, turned into the world frame and taken about the tool tip.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..compiled import FloatArray

__all__ = ["ContactSensor"]


class ContactSensor:
    """Sums the wrench that the bodies in ``body_ids`` exert on everything else [N, Nm]."""

    def __init__(self, model: mujoco.MjModel, body_ids: set[int], site_id: int) -> None:
        self.model = model
        self.site_id = site_id
        self._is_tool_geom = np.array(
            [int(model.geom_bodyid[g]) in body_ids for g in range(model.ngeom)]
        )
        self._f6 = np.zeros(6)
        self._fw = np.zeros(3)

    def read(self, data: mujoco.MjData, out: FloatArray) -> FloatArray:
        """Write the wrench (world frame, torque about the tool tip) into ``out`` (6,)."""
        out[:] = 0.0
        tip = data.site_xpos[self.site_id]
        for i in range(data.ncon):
            con = data.contact[i]
            g1, g2 = con.geom1, con.geom2
            on1, on2 = self._is_tool_geom[g1], self._is_tool_geom[g2]
            if on1 == on2:
                continue
            mujoco.mj_contactForce(self.model, data, i, self._f6)
            frame = con.frame.reshape(3, 3)  # rows: normal (geom1 -> geom2), two tangents
            self._fw[:] = frame.T @ self._f6[:3]  # force of geom1 on geom2, world
            torque = frame.T @ self._f6[3:]
            sign = 1.0 if on1 else -1.0  # we want the force the tool exerts on the other geom
            out[:3] += sign * self._fw
            out[3:] += sign * (np.cross(con.pos - tip, self._fw) + torque)
        return out
