"""The wrench the tool exerts on the world, as an ideal force/torque sensor at the tool sees it.

MuJoCo's ``mj_rnePostConstraint`` computes, per body, the external wrench acting on it
(``cfrc_ext``: contact forces and applied forces, world frame, about the centre of mass of the
body's kinematic tree). The tool exerts the opposite on the world; we report it about the tool
tip. (A loop over ``mj_contactForce`` gives the same numbers for contacts alone, twenty times
slower; a test keeps the two in agreement.)
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..compiled import FloatArray

__all__ = ["ContactSensor"]


class ContactSensor:
    """The wrench that the bodies in ``body_ids`` exert on everything else [N, Nm]."""

    def __init__(self, model: mujoco.MjModel, body_ids: set[int], site_id: int) -> None:
        self.model = model
        self.site_id = site_id
        self._bodies = np.array(sorted(body_ids), dtype=np.int64)
        self._root = int(model.body_rootid[self._bodies[0]])
        if any(int(model.body_rootid[b]) != self._root for b in self._bodies):
            raise ValueError("the sensed bodies must belong to one kinematic tree")
        self._data: mujoco.MjData | None = None
        self._w: FloatArray | None = None
        self._com = np.zeros(3)
        self._tip = np.zeros(3)

    def read(self, data: mujoco.MjData, out: FloatArray) -> FloatArray:
        """Write the wrench (world frame, torque about the tool tip) into ``out`` (6,); call
        after ``mj_step`` (or ``mj_forward``)."""
        mujoco.mj_rnePostConstraint(self.model, data)
        if data is not self._data:  # views of this data's rows, made once
            self._data = data
            b = self._bodies
            self._w = data.cfrc_ext[b[0]] if len(b) == 1 else None
            self._com = data.subtree_com[self._root]
            self._tip = data.site_xpos[self.site_id]
        w = self._w if self._w is not None else data.cfrc_ext[self._bodies].sum(axis=0)
        t0, t1, t2, f0, f1, f2 = w.tolist()
        c0, c1, c2 = self._com.tolist()
        p0, p1, p2 = self._tip.tolist()
        # on the world: f = −f_ext; about the tip: τ_tip = τ_c − (p − c) × f_ext, negated
        fx, fy, fz = -f0, -f1, -f2
        rx, ry, rz = p0 - c0, p1 - c1, p2 - c2
        out[:] = (
            fx,
            fy,
            fz,
            -t0 - (ry * fz - rz * fy),
            -t1 - (rz * fx - rx * fz),
            -t2 - (rx * fy - ry * fx),
        )
        return out
