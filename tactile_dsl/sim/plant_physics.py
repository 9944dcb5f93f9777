"""The plant's physics in a scene's MuJoCo model: what the simulated arm does that the
controller's model (the skill's tool on the Panda's identified model) does not know.

- friction in the arm's seven joints (:class:`JointFriction`): Gaz et al.'s identified sigmoid
  of the joint velocity (:data:`~tactile_dsl.plant.PANDA_FRICTION_PHI1` and the others),
  applied as a joint torque each step from the velocity the step starts from;
- the links' and the tool's masses off the model's (:func:`set_mass_errors`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..compiled import FloatArray
from ..plant import PANDA_FRICTION_PHI1, PANDA_FRICTION_PHI2, PANDA_FRICTION_PHI3, MassErrors

__all__ = ["LINK_BODIES", "TOOL_BODY", "JointFriction", "set_mass_errors"]

LINK_BODIES = tuple(f"panda_link{i}" for i in range(1, 8))  # the moving links, joint 1's first
TOOL_BODY = "tool"


class JointFriction:
    """τ_f(q̇) = φ1 / (1 + exp(−φ2 (q̇ + φ3))) − φ1 / (1 + exp(−φ2 φ3)) for the seven arm
    joints, φ1 × ``scale``; :meth:`apply` writes −τ_f (the torque friction exerts on the
    joints) into ``out`` (7,) [Nm] in place.

    Explicit in q̇: stable at 1 ms while φ1 φ2 / 4 · dt is well below the joints' inertia
    (at most 2 Nm s/rad × 1 ms against at least ~10⁻² kg m² about joint 7 with a tool)."""

    def __init__(self, scale: float) -> None:
        self.phi1 = scale * np.array(PANDA_FRICTION_PHI1)
        self.phi2 = np.array(PANDA_FRICTION_PHI2)
        self.phi3 = np.array(PANDA_FRICTION_PHI3)
        self._offset = self.phi1 / (1.0 + np.exp(-self.phi2 * self.phi3))  # τ_f(0) = 0
        self._tmp = np.zeros(7)

    def torque(self, dq: FloatArray) -> FloatArray:
        """τ_f(q̇) (7,) [Nm] (a new array; for tests and plots)."""
        out = np.zeros(7)
        self.apply(dq, out)
        return -out

    def apply(self, dq: FloatArray, out: FloatArray) -> None:
        t = self._tmp
        np.add(dq, self.phi3, out=t)
        t *= self.phi2
        np.negative(t, out=t)
        np.exp(t, out=t)
        t += 1.0
        np.divide(self.phi1, t, out=t)
        t -= self._offset
        np.negative(t, out=out)


def set_mass_errors(model: mujoco.MjModel, errors: MassErrors) -> None:
    """Scale the links' masses and inertias and the tool's mass (its inertia with it), move the
    tool's centre of mass (in its body frame, the flange's), and recompute the model's derived
    constants (on a scratch MjData: MuJoCo evaluates them at qpos0, which would overwrite a
    scene's start state)."""
    for name, factor in zip(LINK_BODIES, errors.link_factors, strict=True):
        b = model.body(name).id
        model.body_mass[b] *= factor
        model.body_inertia[b] *= factor
    b = model.body(TOOL_BODY).id
    model.body_mass[b] *= errors.tool_factor
    model.body_inertia[b] *= errors.tool_factor
    model.body_ipos[b] += np.asarray(errors.tool_com_offset, float)
    mujoco.mj_setConst(model, mujoco.MjData(model))
