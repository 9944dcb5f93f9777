"""Motion encoding: DMPs (eqs. 3–7 of the seed; Ude et al. 2014 for orientation) and the
look-up tables a primitive's motion is read from in the control loop.

Modules: :mod:`~.basis` (canonical system, basis functions, forcing scale), :mod:`~.fit`
(weights from demonstrations), :mod:`~.position_dmp`, :mod:`~.quaternion_dmp` (with its chunked
integrator), :mod:`~.trajectory` (the tables of one primitive).
"""

from __future__ import annotations

from .basis import DmpConstants
from .position_dmp import PositionDmp, unit_rollout
from .quaternion_dmp import QuaternionDmp
from .trajectory import MotionSample, PrimitiveMotion

__all__ = [
    "DmpConstants",
    "MotionSample",
    "PositionDmp",
    "PrimitiveMotion",
    "QuaternionDmp",
    "unit_rollout",
]
