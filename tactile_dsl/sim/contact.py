"""The contact wrench the tool exerts on the world, as an ideal force/torque sensor would see it.

MuJoCo's contact forces are summed over the contacts that involve the tool's geoms, turned from
each contact's frame into the world frame and taken about the tool tip. With the elliptic
friction cone used here, a contact's constraint forces ``efc_force[efc_address : +dim]`` are
its force in the contact frame (normal, two tangents, torsion, two rolling), the same numbers
``mj_contactForce`` returns; reading them directly keeps the 1 kHz loop cheap.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..compiled import FloatArray

__all__ = ["ContactSensor"]


class ContactSensor:
    """Sums the wrench that the bodies in ``body_ids`` exert on everything else [N, Nm]."""

    def __init__(self, model: mujoco.MjModel, body_ids: set[int], site_id: int) -> None:
        if model.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:
            raise ValueError("the contact sensor reads efc_force as an elliptic cone's forces")
        self.model = model
        self.site_id = site_id
        self._is_tool_geom = np.array(
            [int(model.geom_bodyid[g]) in body_ids for g in range(model.ngeom)]
        )

    def read(self, data: mujoco.MjData, out: FloatArray) -> FloatArray:
        """Write the wrench (world frame, torque about the tool tip) into ``out`` (6,)."""
        out[:] = 0.0
        n = data.ncon
        if n == 0:
            return out
        con = data.contact
        g1, g2 = con.geom1, con.geom2
        tool = self._is_tool_geom
        sel = tool[g1] != tool[g2]
        if not sel.any():
            return out
        efc = data.efc_force
        tip = data.site_xpos[self.site_id]
        tx, ty, tz = float(tip[0]), float(tip[1]), float(tip[2])
        frames, positions, adrs, dims = con.frame, con.pos, con.efc_address, con.dim
        fx = fy = fz = mx = my = mz = 0.0
        for i in np.flatnonzero(sel):
            a, dim = int(adrs[i]), int(dims[i])
            if a < 0:
                continue
            fr = frames[i]  # rows: normal (geom1 -> geom2), tangent 1, tangent 2
            f0 = float(efc[a])
            f1 = float(efc[a + 1]) if dim > 1 else 0.0
            f2 = float(efc[a + 2]) if dim > 1 else 0.0
            t0 = float(efc[a + 3]) if dim > 3 else 0.0
            t1 = float(efc[a + 4]) if dim > 4 else 0.0
            t2 = float(efc[a + 5]) if dim > 5 else 0.0
            # force of geom1 on geom2, world; we want the tool's on the other geom
            s = 1.0 if tool[g1[i]] else -1.0
            wx = s * (fr[0] * f0 + fr[3] * f1 + fr[6] * f2)
            wy = s * (fr[1] * f0 + fr[4] * f1 + fr[7] * f2)
            wz = s * (fr[2] * f0 + fr[5] * f1 + fr[8] * f2)
            px, py, pz = (
                float(positions[i, 0]) - tx,
                float(positions[i, 1]) - ty,
                float(positions[i, 2]) - tz,
            )
            fx += wx
            fy += wy
            fz += wz
            mx += py * wz - pz * wy + s * (fr[0] * t0 + fr[3] * t1 + fr[6] * t2)
            my += pz * wx - px * wz + s * (fr[1] * t0 + fr[4] * t1 + fr[7] * t2)
            mz += px * wy - py * wx + s * (fr[2] * t0 + fr[5] * t1 + fr[8] * t2)
        out[0], out[1], out[2], out[3], out[4], out[5] = fx, fy, fz, mx, my, mz
        return out
